//! The serde view of model.json v1: the only code that knows the schema's spelling.
//! Numbers stay as their decimal text (serde_json's arbitrary_precision), so that
//! "exactly on the grid" can be judged on the number as written.

use serde::Deserialize;
use serde_json::Value;

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct ModelDoc {
    pub format: String,
    pub name: String,
    pub input: InputDoc,
    pub layers: Vec<LayerDoc>,
    #[serde(default)]
    pub output: Option<OutputDoc>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct InputDoc {
    pub size: Value,
    pub quant: Value,
    #[serde(default)]
    pub names: Option<Vec<String>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct OutputDoc {
    #[serde(default)]
    pub names: Option<Vec<String>>,
}

/// A layer with every field any layer type may carry; validation checks which belong to which type.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct LayerDoc {
    #[serde(rename = "type")]
    pub kind: String,
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub units: Option<Value>,
    #[serde(default)]
    pub weight_quant: Option<Value>,
    #[serde(default)]
    pub bias_quant: Option<Value>,
    #[serde(default)]
    pub accum_quant: Option<Value>,
    #[serde(default)]
    pub result_quant: Option<Value>,
    #[serde(default)]
    pub kernel: Option<Value>,
    #[serde(default)]
    pub kernel_raw: Option<Value>,
    #[serde(default)]
    pub bias: Option<Value>,
    #[serde(default)]
    pub bias_raw: Option<Value>,
    #[serde(default)]
    pub use_bias: Option<bool>,
    #[serde(default)]
    pub quant: Option<Value>,
    #[serde(default)]
    pub table: Option<Value>,
    #[serde(default)]
    pub implementation: Option<Value>,
    #[serde(default)]
    pub table_size: Option<Value>,
    #[serde(default)]
    pub exp_table_size: Option<Value>,
    #[serde(default)]
    pub inv_table_size: Option<Value>,
    #[serde(default)]
    pub exp_table_quant: Option<Value>,
    #[serde(default)]
    pub inv_table_quant: Option<Value>,
    #[serde(default)]
    pub inv_inp_quant: Option<Value>,
    #[serde(default)]
    pub inp_norm_quant: Option<Value>,
    #[serde(default)]
    pub exp_scale: Option<Value>,
    #[serde(default)]
    pub with_max: Option<Value>,
}

impl LayerDoc {
    /// Names of the fields present (for "field X is not allowed on a Y layer").
    pub fn present_fields(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        macro_rules! chk {
            ($($f:ident),*) => { $( if self.$f.is_some() { v.push(stringify!($f)); } )* };
        }
        chk!(
            units,
            weight_quant,
            bias_quant,
            accum_quant,
            result_quant,
            kernel,
            kernel_raw,
            bias,
            bias_raw,
            use_bias,
            quant,
            table,
            implementation,
            table_size,
            exp_table_size,
            inv_table_size,
            exp_table_quant,
            inv_table_quant,
            inv_inp_quant,
            inp_norm_quant,
            exp_scale,
            with_max
        );
        v
    }
}

/// A schema error: where (the JSON path, e.g. `layers[2].unitz`) and what serde said.
pub struct ParseError {
    pub path: String,
    pub message: String,
    pub syntax: bool,
}

/// Parses the text of a model file. Errors carry line and column, and the path of the field.
pub fn parse(text: &str) -> Result<ModelDoc, ParseError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize::<_, ModelDoc>(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        ParseError {
            path,
            syntax: inner.is_syntax() || inner.is_eof(),
            message: inner.to_string(),
        }
    })
}
