use mlp2rtl::hw::build::{LayerChoice, Plan, build};
use mlp2rtl::model::{LayerKind, LoadOptions, load_file};
use mlp2rtl::sim::{Drive, Sim};
#[test]
fn simspeed() {
    for m in ["cartpole", "f1tenth"] {
        let net = load_file(
            std::path::Path::new(&format!("models/{m}.json")),
            &LoadOptions::default(),
        )
        .unwrap();
        let plan = Plan {
            layers: net
                .layers
                .iter()
                .map(|l| match &l.kind {
                    LayerKind::Dense(_) => LayerChoice::Lut,
                    LayerKind::Act(_) => LayerChoice::Act {
                        lanes: l.n_in,
                        block: false,
                    },
                })
                .collect(),
        };
        let dev = mlp2rtl::target::find("zynq7020").unwrap();
        let dp = build(&net, &plan, dev, 200.0).unwrap();
        let mut sim = Sim::new(&dp);
        let d = Drive {
            rst: false,
            in_valid: true,
            in_data: vec![3; net.input.size],
        };
        let t = std::time::Instant::now();
        for _ in 0..20000 {
            sim.step(&d);
        }
        let r = mlp2rtl::reference::Reference::new(&net);
        let t2 = std::time::Instant::now();
        for i in 0..20000 {
            std::hint::black_box(r.eval(&vec![i as i128 % 7; net.input.size]));
        }
        eprintln!(
            "{m}: nodes {} sim {:?}/cycle ref {:?}/vec",
            dp.graph.node_count(),
            t.elapsed() / 20000,
            t2.elapsed() / 20000
        );
    }
}
