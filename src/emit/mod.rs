//! Back ends that write text: Verilog, TCL/XDC, reports. Templates in templates/ hold the text;
//! the choices are made in Rust and passed in as plain context values.

pub mod hls;
pub mod verilog;

/// Renders an embedded template. Templates are part of the binary, so a failure is a bug.
pub fn render(name: &str, template: &str, ctx: &tera::Context) -> String {
    let mut t = tera::Tera::default();
    t.autoescape_on(vec![]);
    t.add_raw_template(name, template)
        .unwrap_or_else(|e| panic!("template {name}: {e}"));
    t.render(name, ctx)
        .unwrap_or_else(|e| panic!("template {name}: {e:?}"))
}
