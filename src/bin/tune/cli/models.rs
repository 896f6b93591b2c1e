//! Reading model files.

use crate::exit::bad;
use crate::io::read_text;
use anyhow::Context as _;
use anyhow::Result;
use attune::spec::Model;
use std::path::Path;

/// Reads and validates a model file read as a rate loop; errors name the file, the key and the
/// reason, and every warning is printed.
pub fn load_model(path: &Path) -> Result<Model> {
    load(path, true)
}

/// [`load_model`] for any LTI model (`tune norm`): the rate-loop warnings do not apply.
pub fn load_any_model(path: &Path) -> Result<Model> {
    load(path, false)
}

fn load(path: &Path, rate_loop: bool) -> Result<Model> {
    let text = read_text(path)?;
    let model = Model::parse(&text).with_context(|| bad(path.display()))?;
    let rate = if rate_loop { &model.rate_warnings[..] } else { &[] };
    for w in model.warnings.iter().chain(rate) {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(model)
}
