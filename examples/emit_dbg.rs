use mlp2rtl::hw::build::{LayerChoice, Plan, build};
use mlp2rtl::model::{LayerKind, LoadOptions, load_file};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let net = load_file(std::path::Path::new(&a[1]), &LoadOptions::default()).unwrap();
    let dsp: Option<usize> = a.get(3).and_then(|s| s.parse().ok());
    let lanes: Option<usize> = a.get(4).and_then(|s| s.parse().ok());
    let plan = Plan {
        layers: net
            .layers
            .iter()
            .map(|l| match &l.kind {
                LayerKind::Dense(_) => match dsp {
                    Some(p) => LayerChoice::Dsp { dsps: p },
                    None => LayerChoice::Lut,
                },
                LayerKind::Act(_) => LayerChoice::Act {
                    lanes: lanes.unwrap_or(l.n_in),
                    block: false,
                },
            })
            .collect(),
    };
    let dev = mlp2rtl::target::find("zynq7020").unwrap();
    let dp = build(&net, &plan, dev, 200.0).unwrap();
    let files = mlp2rtl::emit::verilog::emit(&dp, "generated", &net.hash, dev.part);
    std::fs::create_dir_all(&a[2]).unwrap();
    for f in files {
        std::fs::write(format!("{}/{}", a[2], f.name), f.text).unwrap();
    }
    eprintln!("latency {} ii {}", dp.latency, dp.ii);
}
