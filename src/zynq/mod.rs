//! Processor integration (`--interface axi-lite|axi-stream`): bus wrappers around the core, the C
//! driver for the processor, Vivado IP packaging, a Zynq block design and a FuseSoC core file.
//! Everything is rendered from templates/ with values computed here; the wrappers and the driver
//! are exercised against the reference by `verify --interface` (see `sim`).

pub mod bus_verify;
pub mod cdriver;

use crate::emit;
use crate::error::Result;
use crate::hw::Datapath;
use crate::target::Device;
use serde::Serialize;

/// How the core is presented to the system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    /// The bare core (clk, rst, in_valid/in_ready/in_data, out_valid/out_data).
    None,
    AxiLite,
    AxiStream,
}

impl Interface {
    pub fn name(self) -> &'static str {
        match self {
            Interface::None => "none",
            Interface::AxiLite => "axi-lite",
            Interface::AxiStream => "axi-stream",
        }
    }
    /// Suffix of the wrapper module (`<name>_axil`, `<name>_axis`).
    pub fn suffix(self) -> &'static str {
        match self {
            Interface::None => "",
            Interface::AxiLite => "_axil",
            Interface::AxiStream => "_axis",
        }
    }
}

/// Byte offsets of the AXI-Lite registers.
pub const REG_CTRL: u32 = 0x00;
pub const REG_STATUS: u32 = 0x04;
pub const REG_HASH_LO: u32 = 0x08;
pub const REG_HASH_HI: u32 = 0x0C;
pub const REG_LATENCY: u32 = 0x10;
pub const REG_II: u32 = 0x14;
pub const REG_IN_SHAPE: u32 = 0x18;
pub const REG_OUT_SHAPE: u32 = 0x1C;
pub const REG_COUNT: u32 = 0x20;
pub const REG_MAGIC: u32 = 0x24;
pub const MAGIC: u32 = 0x4D4C_5032;
/// First input word (byte offset).
pub const IN_BASE: u32 = 0x40;

/// The shape of the bus side of a design.
#[derive(Clone, Debug, Serialize)]
pub struct Geometry {
    pub n_in: usize,
    pub w_in: u32,
    pub n_out: usize,
    pub w_out: u32,
    pub in_bits: u32,
    pub out_bits: u32,
    /// 32-bit words of in_data / out_data (dense packing, element 0 in the low bits of word 0;
    /// with per-element formats each element in its own bits, see `Slot`).
    pub in_words: u32,
    pub out_words: u32,
    /// Byte offsets of IN[0] and OUT[0].
    pub in_base: u32,
    pub out_base: u32,
    /// AXI-Lite address width (at least 12: one 4 KiB page).
    pub addr_bits: u32,
    pub latency: u32,
    pub ii: u32,
    /// Where each element sits in the bus words (empty: dense, `w_in` / `w_out` bits each).
    pub in_slots: Vec<Slot>,
    pub out_slots: Vec<Slot>,
}

/// An element of a vector with per-element formats on the bus: its own code, `bits` bits from
/// bit `pos` of the words (0 bits: absent), and in the core's port the same value in the
/// layer-wide format, whose code is this one shifted left by `shift` (sign- or zero-extended
/// as `signed` says).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Slot {
    pub pos: u32,
    pub bits: u32,
    pub shift: u32,
    pub signed: bool,
}

/// The slots of elements of formats `elems` in a port of the layer-wide format `common`.
fn slots(elems: &[crate::quant::Format], common: &crate::quant::Format) -> Vec<Slot> {
    let mut pos = 0;
    elems
        .iter()
        .map(|e| {
            let s = Slot {
                pos,
                bits: e.bits,
                shift: if e.bits == 0 {
                    0
                } else {
                    (common.frac() - e.frac()).max(0) as u32
                },
                signed: e.signed,
            };
            pos += e.bits;
            s
        })
        .collect()
}

fn clog2(v: u64) -> u32 {
    if v <= 1 {
        0
    } else {
        64 - (v - 1).leading_zeros()
    }
}

impl Geometry {
    pub fn new(dp: &Datapath) -> Geometry {
        let in_slots = slots(&dp.in_elems, &dp.in_fmt);
        let out_slots = slots(&dp.out_elems, &dp.out_fmt);
        let packed = |sl: &[Slot], n: usize, w: u32| {
            if sl.is_empty() {
                n as u32 * w
            } else {
                sl.iter().map(|s| s.bits).sum()
            }
        };
        let in_bits = packed(&in_slots, dp.n_in, dp.in_fmt.bits);
        let out_bits = packed(&out_slots, dp.n_out, dp.out_fmt.bits);
        let in_words = in_bits.div_ceil(32).max(1);
        let out_words = out_bits.div_ceil(32).max(1);
        let out_base = IN_BASE + 4 * in_words;
        let end = out_base as u64 + 4 * out_words as u64;
        Geometry {
            n_in: dp.n_in,
            w_in: dp.in_fmt.bits,
            n_out: dp.n_out,
            w_out: dp.out_fmt.bits,
            in_bits,
            out_bits,
            in_words,
            out_words,
            in_base: IN_BASE,
            out_base,
            addr_bits: clog2(end).max(12),
            latency: dp.latency,
            ii: dp.ii,
            in_slots,
            out_slots,
        }
    }
    /// The core's in_data from the bus bits `src`: (declaration lines, the port's expression).
    /// Dense: the low in_bits of `src`. With per-element formats, `core_in`: each element's
    /// code extended and shifted into its slot of the layer-wide format (a 0-bit one is 0).
    fn in_unpack(&self, src: &str) -> (String, String) {
        if self.in_slots.is_empty() {
            return (String::new(), format!("{src}[{}:0]", self.in_bits - 1));
        }
        let w = self.w_in;
        let parts: Vec<String> = self
            .in_slots
            .iter()
            .rev()
            .map(|s| {
                if s.bits == 0 {
                    return format!("{w}'d0");
                }
                let top = s.pos + s.bits - 1;
                let mut p = Vec::new();
                let ext = w.saturating_sub(s.bits + s.shift);
                if ext > 0 {
                    p.push(if s.signed {
                        format!("{{{ext}{{{src}[{top}]}}}}")
                    } else {
                        format!("{ext}'d0")
                    });
                }
                p.push(format!("{src}[{top}:{}]", s.pos));
                if s.shift > 0 {
                    p.push(format!("{}'d0", s.shift));
                }
                p.join(", ")
            })
            .collect();
        (
            format!(
                "    // each element from its own bits into its slot of the layer-wide format
    wire [{}:0] core_in = {{
        {}
    }};
",
                self.n_in as u32 * w - 1,
                parts.join(
                    ",
        "
                )
            ),
            "core_in".into(),
        )
    }
    /// The bus bits of the core's out_data `src`: (declaration lines, the expression). Dense:
    /// `src` itself. With per-element formats, `core_pk`: each element's own code taken from its
    /// slot (the bits around it are copies of its sign or zeros, and sunk unread).
    fn out_pack(&self, src: &str) -> (String, String) {
        if self.out_slots.is_empty() {
            return (String::new(), src.into());
        }
        let w = self.w_out;
        let mut parts = Vec::new();
        let mut unread = Vec::new();
        for (e, s) in self.out_slots.iter().enumerate().rev() {
            let base = e as u32 * w;
            let (lo, hi) = (base + s.shift, base + s.shift + s.bits);
            if s.bits > 0 {
                parts.push(format!("{src}[{}:{lo}]", hi - 1));
            }
            if hi < base + w {
                unread.push(format!("{src}[{}:{hi}]", base + w - 1));
            }
            if lo > base {
                unread.push(format!("{src}[{}:{base}]", lo - 1));
            }
        }
        let mut d = format!(
            "    // each element's own code from its slot of the layer-wide format
    wire [{}:0] core_pk = {{
        {}
    }};
",
            self.out_bits - 1,
            parts.join(
                ",
        "
            )
        );
        if !unread.is_empty() {
            d.push_str(&format!(
                "    wire core_out_unused = &{{1'b0,
        {}
    }};
",
                unread.join(
                    ",
        "
                )
            ));
        }
        (d, "core_pk".into())
    }
    /// IN_SHAPE / OUT_SHAPE register values (count | width << 16 | words << 24, each field clipped).
    pub fn in_shape(&self) -> u32 {
        shape(self.n_in, self.w_in, self.in_words)
    }
    pub fn out_shape(&self) -> u32 {
        shape(self.n_out, self.w_out, self.out_words)
    }
    /// Bus cycles of one AXI-Lite inference by a master that issues one transaction at a time and
    /// takes every response in the cycle it appears (the wrapper answers a write or read in the
    /// next cycle, so each access takes 2 cycles): IN_WORDS writes (the last one starts the core,
    /// AUTO_START), STATUS polls every 2 cycles until DONE, then OUT_WORDS reads. The vector
    /// enters the core the cycle after the last write and DONE is visible LATENCY + 1 cycles later.
    /// `verify --interface axi-lite` measures this number on the RTL.
    pub fn axil_round_trip_cycles(&self) -> u64 {
        let polls = (self.latency as u64).div_ceil(2) + 1;
        2 * self.in_words as u64 + 2 * polls + 2 * self.out_words as u64
    }
    /// Depth of the AXI-Stream result buffer: enough for full throughput (one vector every
    /// max(II, IN_WORDS, OUT_WORDS) cycles while each stays LATENCY + OUT_WORDS + 2 cycles),
    /// rounded up to a power of two.
    pub fn axis_depth(&self) -> u32 {
        let period = self.ii.max(self.in_words).max(self.out_words).max(1) as u64;
        let need = (self.latency as u64 + self.out_words as u64 + 2).div_ceil(period) + 1;
        need.next_power_of_two().max(2) as u32
    }
    /// Cycles from the first input beat to the last output beat of one vector through the
    /// AXI-Stream wrapper with no stalls on either side.
    pub fn axis_cycles(&self) -> u64 {
        self.in_words as u64 + 1 + self.latency as u64 + self.out_words as u64
    }
}

fn shape(n: usize, w: u32, words: u32) -> u32 {
    (n.min(0xFFFF) as u32) | (w.min(0xFF) << 16) | (words.min(0xFF) << 24)
}

/// The model hash (16 hex digits) as (low, high) 32-bit halves in hex.
pub fn hash_words(hash: &str) -> (String, String) {
    let h = format!("{:0>16}", &hash[..hash.len().min(16)]);
    (h[8..16].to_string(), h[0..8].to_string())
}

fn vpad(bits: u32, words: u32, sig: &str) -> String {
    let pad = words * 32 - bits;
    if pad == 0 {
        sig.to_string()
    } else {
        format!("{{{pad}'d0, {sig}}}")
    }
}

/// The wrapper module's Verilog: `<name>_axil.v` or `<name>_axis.v`.
pub fn wrapper(
    dp: &Datapath,
    iface: Interface,
    banner: &str,
    hash: &str,
) -> Option<(String, String)> {
    let g = Geometry::new(dp);
    let (lo, hi) = hash_words(hash);
    let mut c = tera::Context::new();
    c.insert("banner", banner);
    c.insert("name", &dp.name);
    c.insert("latency", &g.latency);
    c.insert("ii", &g.ii);
    c.insert("in_bits", &g.in_bits);
    c.insert("out_bits", &g.out_bits);
    c.insert("in_words", &g.in_words);
    c.insert("out_words", &g.out_words);
    c.insert("core_out_bits", &(g.n_out as u32 * g.w_out));
    let src = if iface == Interface::AxiStream {
        "vec"
    } else {
        "in_q"
    };
    let (in_unpack, in_data) = g.in_unpack(src);
    c.insert("in_unpack", &in_unpack);
    c.insert("in_data", &in_data);
    let (out_pack, out_data) = g.out_pack("core_out");
    c.insert("out_pack", &out_pack);
    c.insert("out_data", &out_data);
    match iface {
        Interface::None => None,
        Interface::AxiLite => {
            c.insert("hash_lo", &lo);
            c.insert("hash_hi", &hi);
            c.insert("addr_bits", &g.addr_bits);
            c.insert("in_base", &(g.in_base / 4));
            c.insert("out_base", &(g.out_base / 4));
            c.insert("in_base_hex", &format!("{:03X}", g.in_base));
            c.insert("out_base_hex", &format!("{:03X}", g.out_base));
            c.insert("in_shape", &format!("{:08x}", g.in_shape()));
            c.insert("out_shape", &format!("{:08x}", g.out_shape()));
            let flight = (g.latency as u64).div_ceil(g.ii.max(1) as u64) + 1;
            c.insert("flight_bits", &(clog2(flight + 1) + 1).max(2));
            c.insert("out_pad", &vpad(g.out_bits, g.out_words, "out_q"));
            c.insert("in_range", &(0..g.in_words).collect::<Vec<_>>());
            c.insert("out_range", &(0..g.out_words).collect::<Vec<_>>());
            Some((
                format!("{}_axil.v", dp.name),
                emit::render("axil.v", include_str!("../../templates/axil.v.tera"), &c),
            ))
        }
        Interface::AxiStream => {
            let depth = g.axis_depth();
            c.insert("depth", &depth);
            c.insert("ptr_bits", &clog2(depth as u64).max(1));
            c.insert("credit_bits", &(clog2(depth as u64 + 1)));
            c.insert("in_idx_bits", &clog2(g.in_words as u64).max(1));
            c.insert("out_idx_bits", &clog2(g.out_words as u64).max(1));
            c.insert(
                "head_pad",
                &vpad(g.out_bits, g.out_words, "buf_mem[rd_ptr]"),
            );
            c.insert(
                "vec_unused",
                &if g.in_words * 32 > g.in_bits {
                    format!(", vec[{}:{}]", g.in_words * 32 - 1, g.in_bits)
                } else {
                    String::new()
                },
            );
            Some((
                format!("{}_axis.v", dp.name),
                emit::render("axis.v", include_str!("../../templates/axis.v.tera"), &c),
            ))
        }
    }
}

/// What the report says about the bus side.
#[derive(Serialize, Clone, Debug)]
pub struct InterfaceReport {
    pub kind: &'static str,
    pub top: String,
    pub in_words: u32,
    pub out_words: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axil_round_trip_cycles: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axil_round_trip_us: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_buffer_results: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_cycles_per_vector: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_first_in_to_last_out_cycles: Option<u64>,
}

pub fn report(dp: &Datapath, iface: Interface, clock_mhz: f64) -> Option<InterfaceReport> {
    let g = Geometry::new(dp);
    let us = |c: u64| (c as f64 / clock_mhz * 1000.0).round() / 1000.0;
    let mut r = InterfaceReport {
        kind: iface.name(),
        top: format!("{}{}", dp.name, iface.suffix()),
        in_words: g.in_words,
        out_words: g.out_words,
        axil_round_trip_cycles: None,
        axil_round_trip_us: None,
        axis_buffer_results: None,
        axis_cycles_per_vector: None,
        axis_first_in_to_last_out_cycles: None,
    };
    match iface {
        Interface::None => return None,
        Interface::AxiLite => {
            let c = g.axil_round_trip_cycles();
            r.axil_round_trip_cycles = Some(c);
            r.axil_round_trip_us = Some(us(c));
        }
        Interface::AxiStream => {
            r.axis_buffer_results = Some(g.axis_depth());
            r.axis_cycles_per_vector = Some(g.ii.max(g.in_words).max(g.out_words) as u64);
            r.axis_first_in_to_last_out_cycles = Some(g.axis_cycles());
        }
    }
    Some(r)
}

/// The lines the text report gets for an interface.
pub fn report_text(r: &InterfaceReport, clock_mhz: f64) -> String {
    let mut s = format!(
        "\ninterface    {} ({}): {} input word(s), {} output word(s) of 32 bits\n",
        r.kind, r.top, r.in_words, r.out_words
    );
    if let (Some(c), Some(us)) = (r.axil_round_trip_cycles, r.axil_round_trip_us) {
        s.push_str(&format!(
            "round trip   {c} bus cycles = {us} µs at {clock_mhz} MHz (write inputs with auto-start, poll STATUS, read outputs; zero-wait master)\n"
        ));
    }
    if let (Some(d), Some(p), Some(f)) = (
        r.axis_buffer_results,
        r.axis_cycles_per_vector,
        r.axis_first_in_to_last_out_cycles,
    ) {
        let us = (f as f64 / clock_mhz * 1000.0).round() / 1000.0;
        s.push_str(&format!(
            "stream       one vector every {p} cycle(s); first input beat to last output beat {f} cycles = {us} µs; result buffer {d}\n"
        ));
    }
    s
}

/// All files an interface adds to the output folder: the wrapper, the C driver, package_ip.tcl,
/// board.tcl (Zynq-7000 targets) and the FuseSoC core file. `core_sources` are the core's
/// Verilog files.
pub fn files(
    dp: &Datapath,
    iface: Interface,
    dev: &Device,
    net: &crate::model::Network,
    banner: &str,
    core_sources: &[String],
    clock_mhz: f64,
) -> Vec<(String, String)> {
    let Some(w) = wrapper(dp, iface, banner, &net.hash) else {
        return vec![];
    };
    let g = Geometry::new(dp);
    let mut out = vec![w.clone()];
    let (h, cfile) = cdriver::driver(dp, net, iface, banner);
    out.push((format!("{}.h", dp.name), h));
    out.push((format!("{}.c", dp.name), cfile));
    let mut sources: Vec<String> = core_sources.to_vec();
    sources.push(w.0.clone());
    let top = format!("{}{}", dp.name, iface.suffix());
    let mut c = tera::Context::new();
    c.insert("banner", banner);
    c.insert("name", &dp.name);
    c.insert("top", &top);
    c.insert("part", dev.part);
    c.insert("clock_mhz", &clock_mhz);
    c.insert("clock_hz", &((clock_mhz * 1e6).round() as u64));
    c.insert("sources", &sources);
    c.insert("xdc", &format!("{top}.xdc"));
    c.insert("period_ns", &format!("{:.3}", 1000.0 / clock_mhz));
    c.insert("axil", &(iface == Interface::AxiLite));
    c.insert("hash", &net.hash);
    c.insert("latency", &g.latency);
    c.insert("ii", &g.ii);
    c.insert("version", crate::VERSION);
    c.insert(
        "description",
        &format!(
            "{} ({}), {} in x {}, {} out x {}, LATENCY {} II {}",
            dp.name,
            iface.name(),
            g.n_in,
            net.input.fmt,
            g.n_out,
            net.output_fmt(),
            g.latency,
            g.ii
        ),
    );
    out.push((
        format!("{top}.xdc"),
        emit::render("xdc", include_str!("../../templates/wrapper.xdc.tera"), &c),
    ));
    out.push((
        "package_ip.tcl".into(),
        emit::render(
            "package_ip.tcl",
            include_str!("../../templates/package_ip.tcl.tera"),
            &c,
        ),
    ));
    if dev.family.starts_with("Zynq-7000") {
        out.push((
            "board.tcl".into(),
            emit::render(
                "board.tcl",
                include_str!("../../templates/board.tcl.tera"),
                &c,
            ),
        ));
    }
    out.push((
        format!("{}.core", dp.name),
        emit::render(
            "core",
            include_str!("../../templates/fusesoc.core.tera"),
            &c,
        ),
    ));
    out
}

/// `mlp2rtl verify --interface ...`: runs `bus_verify::verify_bus` and prints its summary line.
pub fn cmd_verify_bus(
    net: &crate::model::Network,
    art: &crate::Artifacts,
    extra: Vec<Vec<i128>>,
    vectors: usize,
    seed: u64,
    clock_mhz: f64,
) -> Result<()> {
    let opts = bus_verify::BusOptions {
        extra,
        vectors,
        seed,
        cache_dir: crate::output::cache_dir(),
    };
    let s = bus_verify::verify_bus(net, art, &opts)?;
    let build = if s.cached {
        "build cached".to_string()
    } else {
        format!("{:.1} s build", s.build_seconds)
    };
    let us = |c: f64| c / clock_mhz;
    let timing = match (s.round_trip_cycles, s.stream_cycles, s.stream_period) {
        (Some(c), _, _) => format!(
            "round trip {c} bus cycles ({:.3} µs at {clock_mhz} MHz), as reported",
            us(c as f64)
        ),
        (_, Some(c), p) => format!(
            "one vector {c} cycles first beat in to last beat out ({:.3} µs), as reported; {} cycles per vector back to back",
            us(c as f64),
            p.map(|p| format!("{p:.2}")).unwrap_or_else(|| "-".into())
        ),
        _ => String::new(),
    };
    println!(
        "verify {} --interface {}: {} vectors through the C driver and the bus models (random delays{}), 0 mismatches; {} conversions = --quantize-inputs{}; {timing}; {build}, {:.1} s run",
        net.name,
        s.interface,
        s.vectors,
        if art.interface == Interface::AxiStream {
            ", TVALID gaps, TREADY back-pressure"
        } else {
            ""
        },
        s.conversions,
        if s.float_vectors > 0 {
            format!("; {} vectors through the float API", s.float_vectors)
        } else {
            String::new()
        },
        s.run_seconds
    );
    Ok(())
}
