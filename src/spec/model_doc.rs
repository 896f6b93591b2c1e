//! The TOML documents of model files and the checks that turn their values into domain values
//! (the structure; [`super::model`] assembles the model).

use super::finite;
use crate::axis::Axis;
use crate::error::{Error, SpecError};
use crate::linalg::C64;
use nalgebra::DMatrix;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ModelDoc {
    pub(super) name: Option<String>,
    pub(super) axis: Option<Axis>,
    pub(super) input: Option<String>,
    pub(super) torque_nm_per_unit: Option<f64>,
    pub(super) tf: Option<TfDoc>,
    pub(super) ss: Option<SsDoc>,
    pub(super) zpk: Option<ZpkDoc>,
    pub(super) frd: Option<FrdDoc>,
    pub(super) uncertainty: Option<UncertaintyDoc>,
    pub(super) includes: Option<Vec<String>>,
    pub(super) normalization: Option<String>,
    pub(super) frame: Option<String>,
    pub(super) identification: Option<toml::Table>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FrdDoc {
    pub(super) file: Option<String>,
    pub(super) min_coherence: Option<f64>,
    pub(super) unstable_poles: Option<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct UncertaintyDoc {
    pub(super) gain: Option<Vec<f64>>,
    pub(super) delay: Option<Vec<f64>>,
    pub(super) models: Option<Vec<String>>,
    pub(super) samples: Option<i64>,
    pub(super) check_samples: Option<i64>,
}

pub(super) fn range(key: &str, v: Option<Vec<f64>>, positive_lo: bool) -> Result<Option<(f64, f64)>, SpecError> {
    let Some(v) = v else { return Ok(None) };
    if v.len() != 2 {
        return Err(SpecError::new(key, format!("{} values: give [lo, hi]", v.len())));
    }
    let (lo, hi) = (finite(key, v[0])?, finite(key, v[1])?);
    if lo > hi {
        return Err(SpecError::new(key, format!("[{lo}, {hi}]: lo must not exceed hi")));
    }
    if positive_lo && lo <= 0.0 {
        return Err(SpecError::new(key, format!("lo = {lo} must be > 0 (a relative gain)")));
    }
    if !positive_lo && lo < 0.0 {
        return Err(SpecError::new(key, format!("lo = {lo} s is negative; a delay must be >= 0")));
    }
    if positive_lo && (!(1e-3..=1e3).contains(&lo) || !(1e-3..=1e3).contains(&hi)) {
        return Err(SpecError::new(key, format!("[{lo}, {hi}]: a relative gain range must lie within [0.001, 1000]")));
    }
    if !positive_lo && hi > 10.0 {
        return Err(SpecError::new(key, format!("hi = {hi} s: a delay range must stay below 10 s")));
    }
    Ok(Some((lo, hi)))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TfDoc {
    pub(super) num: Option<Vec<f64>>,
    pub(super) den: Option<Vec<f64>>,
    pub(super) delay: Option<f64>,
    pub(super) ts: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SsDoc {
    pub(super) a: Option<Vec<Vec<f64>>>,
    pub(super) b: Option<Vec<Vec<f64>>>,
    pub(super) c: Option<Vec<Vec<f64>>>,
    pub(super) d: Option<Vec<Vec<f64>>>,
    pub(super) delay: Option<f64>,
    pub(super) input_delay: Option<Vec<f64>>,
    pub(super) output_delay: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum Root {
    Real(f64),
    Complex([f64; 2]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ZpkDoc {
    pub(super) zeros: Option<Vec<Root>>,
    pub(super) poles: Option<Vec<Root>>,
    pub(super) gain: Option<f64>,
    pub(super) delay: Option<f64>,
}

pub(super) fn lti_err(key: &str, e: Error) -> SpecError {
    let reason = match e {
        Error::NonFinite(m) | Error::Improper(m) | Error::InvalidArgument(m) | Error::Dimension(m) => m,
        other => other.to_string(),
    };
    SpecError::new(key, reason)
}

pub(super) fn delay_of(key: &str, d: Option<f64>) -> Result<f64, SpecError> {
    let t = finite(key, d.unwrap_or(0.0))?;
    if t < 0.0 {
        return Err(SpecError::new(key, format!("delay {t} s is negative; a delay must be >= 0")));
    }
    Ok(t)
}

pub(super) fn coefficients(key: &str, v: Option<Vec<f64>>) -> Result<Vec<f64>, SpecError> {
    let v = v.ok_or_else(|| SpecError::new(key, "missing"))?;
    if v.is_empty() {
        return Err(SpecError::new(key, "is empty"));
    }
    for (i, &x) in v.iter().enumerate() {
        representable(&format!("{key}[{i}]"), finite(&format!("{key}[{i}]"), x)?)?;
    }
    Ok(v)
}

pub(super) fn matrix(
    key: &str,
    rows: Option<Vec<Vec<f64>>>,
    shape: Option<(usize, usize)>,
) -> Result<DMatrix<f64>, SpecError> {
    let rows = rows.ok_or_else(|| SpecError::new(key, "missing (an array of rows)"))?;
    let nr = rows.len();
    let nc = rows.first().map_or(0, |r| r.len());
    for (i, r) in rows.iter().enumerate() {
        if r.len() != nc {
            return Err(SpecError::new(
                format!("{key}[{i}]"),
                format!("row has {} entries, row 0 has {nc} (ragged matrix)", r.len()),
            ));
        }
        for (j, &x) in r.iter().enumerate() {
            // The key is written only for an error (a 16x16 matrix is 256 of them).
            let ok = x.is_finite() && (x == 0.0 || x.abs() >= f64::MIN_POSITIVE) && x.abs() <= 1e150;
            if !ok {
                let k = format!("{key}[{i}][{j}]");
                representable(&k, finite(&k, x)?)?;
            }
        }
    }
    // An empty matrix written as [] takes its shape from the others.
    if nr == 0 || nc == 0 {
        if let Some((r, c)) = shape {
            if r == 0 || c == 0 {
                return Ok(DMatrix::zeros(r, c));
            }
            return Err(SpecError::new(key, format!("is empty, expected {r}x{c}")));
        }
    }
    if let Some((r, c)) = shape {
        if (nr, nc) != (r, c) {
            return Err(SpecError::new(key, format!("is {nr}x{nc}, expected {r}x{c}")));
        }
    }
    Ok(DMatrix::from_fn(nr, nc, |i, j| rows[i][j]))
}

pub(super) fn roots(key: &str, v: Option<Vec<Root>>, required: bool) -> Result<Vec<C64>, SpecError> {
    let v = match v {
        Some(v) => v,
        None if required => return Err(SpecError::new(key, "missing")),
        None => Vec::new(),
    };
    v.into_iter()
        .enumerate()
        .map(|(i, r)| {
            let z = match r {
                Root::Real(x) => C64::new(x, 0.0),
                Root::Complex([re, im]) => C64::new(re, im),
            };
            finite(&format!("{key}[{i}]"), z.re)?;
            finite(&format!("{key}[{i}]"), z.im)?;
            Ok(z)
        })
        .collect()
}

/// Refuses magnitudes that double precision cannot carry through a realisation: subnormal
/// numbers (they lose digits and stall iterations) and numbers beyond 1e150 (their products
/// overflow).
pub(super) fn representable(key: &str, x: f64) -> Result<f64, SpecError> {
    if x != 0.0 && x.abs() < f64::MIN_POSITIVE {
        return Err(SpecError::new(key, format!("{x:e} is subnormal (below 2.2e-308): write 0, or rescale the model")));
    }
    if x.abs() > 1e150 {
        return Err(SpecError::new(
            key,
            format!("{x:e} is too large to compute with (products overflow beyond 1e308): rescale the model"),
        ));
    }
    Ok(x)
}
