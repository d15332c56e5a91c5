//! Hardware commands (compile, estimate).

use crate::cli::HwArgs;
use crate::error::{Error, ErrorKind, Result};
use crate::model::Network;

pub fn compile(net: &Network, _hw: &HwArgs) -> Result<()> {
    Err(Error::new(
        ErrorKind::Usage,
        format!(
            "{}: hardware generation is not available in this build yet",
            net.source
        ),
    ))
}

pub fn estimate(net: &Network, _hw: &HwArgs, _json: bool) -> Result<()> {
    Err(Error::new(
        ErrorKind::Usage,
        format!(
            "{}: estimation is not available in this build yet",
            net.source
        ),
    ))
}
