//! The C driver (`<name>.h`, `<name>.c`): constants, code conversions and, for AXI-Lite, the
//! register-level inference calls.

use super::{Geometry, Interface};
use crate::hw::Datapath;
use crate::model::Network;
use crate::quant::Format;

fn hex(v: u32) -> String {
    format!("{v:02X}")
}

/// C integer literal of a code (int64_t or uint64_t).
fn c_lit(v: i128, unsigned64: bool) -> String {
    if unsigned64 {
        format!("{}ULL", v as u128)
    } else if v == i64::MIN as i128 {
        "-9223372036854775807LL - 1".to_string()
    } else {
        format!("{v}LL")
    }
}

/// The same value as a C double literal (rounded to double like the C compiler would; the
/// comparisons in the driver only need the rounded value, see the template).
fn c_double(v: i128) -> String {
    format!("{v}.0")
}

struct FmtC {
    ctype: &'static str,
    min: String,
    max: String,
    min_d: String,
    max_d: String,
    mask: String,
    frac: i32,
    signed: i32,
}

fn fmt_c(f: &Format) -> FmtC {
    let unsigned64 = !f.signed && f.bits == 64;
    let mask = if f.bits >= 64 {
        u64::MAX
    } else {
        (1u64 << f.bits) - 1
    };
    FmtC {
        ctype: if unsigned64 { "uint64_t" } else { "int64_t" },
        min: c_lit(f.min_raw(), unsigned64),
        max: c_lit(f.max_raw(), unsigned64),
        min_d: c_double(f.min_raw()),
        max_d: c_double(f.max_raw()),
        mask: format!("0x{mask:X}ull"),
        frac: f.frac(),
        signed: f.signed as i32,
    }
}

fn names(given: &[String], n: usize, prefix: &str) -> Vec<String> {
    (0..n)
        .map(|i| {
            given
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("{prefix}{i}"))
        })
        .collect()
}

/// Renders (`<name>.h`, `<name>.c`).
pub fn driver(dp: &Datapath, net: &Network, iface: Interface, banner: &str) -> (String, String) {
    let g = Geometry::new(dp);
    let (lo, hi) = super::hash_words(&net.hash);
    let fi = fmt_c(&dp.in_fmt);
    let fo = fmt_c(&dp.out_fmt);
    let upper = dp.name.to_ascii_uppercase();
    let in_names = names(&net.input.names, g.n_in, "in");
    let out_names = names(&net.output_names, g.n_out, "out");
    let quoted = |v: &[String]| {
        v.iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let upper_list = |v: &[String]| -> Vec<serde_json::Value> {
        v.iter()
            .map(|n| serde_json::json!({ "upper": n.to_ascii_uppercase() }))
            .collect()
    };
    let mut c = tera::Context::new();
    c.insert("banner", banner);
    c.insert("name", &dp.name);
    c.insert("upper", &upper);
    c.insert("top", &format!("{}{}", dp.name, iface.suffix()));
    c.insert("iface", iface.name());
    c.insert("axil", &(iface == Interface::AxiLite));
    c.insert("hash", &net.hash);
    c.insert("hash_lo", &lo.to_ascii_uppercase());
    c.insert("hash_hi", &hi.to_ascii_uppercase());
    c.insert("latency", &g.latency);
    c.insert("ii", &g.ii);
    c.insert("clock_hz", &((dp.clock_mhz * 1e6).round() as u64));
    c.insert("n_in", &g.n_in);
    c.insert("n_out", &g.n_out);
    c.insert("in_fmt", &dp.in_fmt.to_string());
    c.insert("out_fmt", &dp.out_fmt.to_string());
    c.insert("in_bits", &g.w_in);
    c.insert("out_bits", &g.w_out);
    c.insert("in_frac", &fi.frac);
    c.insert("out_frac", &fo.frac);
    c.insert("neg_in_frac", &(-fi.frac));
    c.insert("neg_out_frac", &(-fo.frac));
    c.insert("in_signed", &fi.signed);
    c.insert("out_signed", &fo.signed);
    c.insert("in_words", &g.in_words);
    c.insert("out_words", &g.out_words);
    c.insert("in_names", &upper_list(&in_names));
    c.insert("out_names", &upper_list(&out_names));
    c.insert("in_name_list", &quoted(&in_names));
    c.insert("out_name_list", &quoted(&out_names));
    c.insert("in_ctype", fi.ctype);
    c.insert("out_ctype", fo.ctype);
    c.insert("in_min", &fi.min);
    c.insert("in_max", &fi.max);
    c.insert("out_min", &fo.min);
    c.insert("out_max", &fo.max);
    c.insert("in_min_d", &fi.min_d);
    c.insert("in_max_d", &fi.max_d);
    c.insert("in_mask", &fi.mask);
    c.insert("out_mask", &fo.mask);
    c.insert(
        "out_sign_extend",
        &(dp.out_fmt.signed && dp.out_fmt.bits < 64),
    );
    // per-element input formats: each element rounds into its own format (its fractional
    // bits, its range), the code then held in the layer-wide one (a shift)
    let elems: Vec<serde_json::Value> = net
        .input
        .elems
        .iter()
        .flatten()
        .map(|ef| {
            let z = ef.bits == 0;
            serde_json::json!({
                "frac": if z { 0 } else { ef.frac() },
                "shift": if z { 0 } else { dp.in_fmt.frac() - ef.frac() },
                "min_d": if z { "0.0".into() } else { c_double(ef.min_raw()) },
                "max_d": if z { "0.0".into() } else { c_double(ef.max_raw()) },
                "zero": z as i32,
            })
        })
        .collect();
    c.insert("in_elems", &elems);
    // per-element packing of the bus words (zynq::Slot): the tables the driver packs by
    let table = |sl: &[super::Slot]| -> Option<serde_json::Value> {
        let list = |f: &dyn Fn(&super::Slot) -> u32| {
            sl.iter()
                .map(|s| f(s).to_string())
                .collect::<Vec<_>>()
                .join(", ")
        };
        (!sl.is_empty()).then(|| {
            serde_json::json!({
                "pos": list(&|s| s.pos),
                "bits": list(&|s| s.bits),
                "shift": list(&|s| s.shift),
                "signed": list(&|s| s.signed as u32),
            })
        })
    };
    c.insert("in_slots", &table(&g.in_slots));
    c.insert("out_slots", &table(&g.out_slots));
    c.insert("reg_ctrl", &hex(super::REG_CTRL));
    c.insert("reg_status", &hex(super::REG_STATUS));
    c.insert("reg_hash_lo", &hex(super::REG_HASH_LO));
    c.insert("reg_hash_hi", &hex(super::REG_HASH_HI));
    c.insert("reg_latency", &hex(super::REG_LATENCY));
    c.insert("reg_ii", &hex(super::REG_II));
    c.insert("reg_in_shape", &hex(super::REG_IN_SHAPE));
    c.insert("reg_out_shape", &hex(super::REG_OUT_SHAPE));
    c.insert("reg_count", &hex(super::REG_COUNT));
    c.insert("reg_magic", &hex(super::REG_MAGIC));
    c.insert("magic", &format!("{:08X}", super::MAGIC));
    c.insert("in_base", &hex(g.in_base));
    c.insert("out_base", &hex(g.out_base));
    c.insert("addr_bits", &g.addr_bits);
    let h = crate::emit::render(
        "driver.h",
        include_str!("../../templates/driver.h.tera"),
        &c,
    );
    let cc = crate::emit::render(
        "driver.c",
        include_str!("../../templates/driver.c.tera"),
        &c,
    );
    (h, cc)
}
