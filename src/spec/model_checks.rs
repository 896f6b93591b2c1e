//! What a model file may say and still be refused or warned about: magnitudes double
//! precision cannot carry, poles it cannot evaluate, and inputs that are valid but probably
//! not what was meant (issue 11 of the project: each of these once printed a wrong number).

use super::model_doc::lti_err;
use crate::error::SpecError;
use crate::linalg::C64;
use crate::lti::TransferFunction;

/// Refuses a denominator whose poles span more than twelve decades: such a model cannot be
/// evaluated in double precision, and it is almost always a typo (a leading coefficient of
/// 1e-14 puts a pole at −1e14 rad/s).
pub(super) fn pole_span(key: &str, g: &TransferFunction) -> Result<(), SpecError> {
    let mags: Vec<f64> =
        g.poles().map_err(|e| lti_err(key, e))?.iter().map(|p| p.norm()).filter(|w| *w > 0.0).collect();
    let (lo, hi) = mags.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &w| (l.min(w), h.max(w)));
    if lo.is_finite() && hi / lo > 1e12 {
        return Err(SpecError::new(
            key,
            format!(
                "the poles span {:.0} decades ({lo:.3e} to {hi:.3e} rad/s), beyond what double precision can evaluate; \
                 is the leading coefficient {:e} a typo?",
                (hi / lo).log10(),
                g.den()[0]
            ),
        ));
    }
    Ok(())
}

/// See [`Model::warnings`] and [`Model::rate_warnings`]: `(general, rate-loop)`.
/// `delay`: the model's (largest) delay; `g`: its transfer function when it has one; `tf_given`:
/// the file gave it as `[tf]` coefficients.
/// What [`plausibility_warnings`] reads of a model.
pub(super) enum Form<'a> {
    /// Given as `[tf]`: coefficients, which can be z-domain ones or place a cluster poorly.
    Tf(&'a TransferFunction),
    /// Given as `[zpk]`.
    Zpk(&'a TransferFunction),
    /// Given as `[ss]`: its poles (the eigenvalues of `A`).
    Ss(Vec<C64>),
}

pub(super) fn plausibility_warnings(
    delay: f64,
    form: Option<Form<'_>>,
    delay_given: bool,
) -> (Vec<String>, Vec<String>) {
    let mut w = Vec::new();
    let mut rate = Vec::new();
    if !delay_given {
        rate.push(
            "no delay key: the delay is taken as 0, but real multirotor rate loops have 3-30 ms (sensor filtering, \
             computation, ESC/motor response); add `delay = <seconds>`"
                .to_string(),
        );
    } else if delay >= 0.2 {
        rate.push(format!(
            "delay = {delay} s is longer than any multirotor rate loop (3-30 ms): milliseconds typed as seconds? \
             ({} ms would be delay = {})",
            delay,
            delay / 1000.0
        ));
    }
    let Some(form) = form else { return (w, rate) };
    // The poles, the denominator (empty for `[ss]`) and whether a zero at 0 cancels a pole there.
    let (poles, den, zero_at_origin, tf) = match form {
        Form::Tf(g) | Form::Zpk(g) => {
            (g.poles().ok(), g.den().to_vec(), g.num().last() == Some(&0.0), matches!(form, Form::Tf(_)).then_some(g))
        }
        // The coefficient checks are about typed coefficients: a state-space model has none.
        Form::Ss(p) => (Some(p), Vec::new(), false, None),
    };
    if let Some(poles) = &poles {
        // z-domain coefficients typed as s-domain: den = [1, -2.9, 2.81, -0.909] has poles near +1,
        // near the unit circle, and alternating signs.
        let alternating = den.len() >= 3 && den.windows(2).all(|p| p[0] * p[1] < 0.0);
        let near_one = poles.iter().all(|p| (p.norm() - 1.0).abs() < 0.2);
        if alternating && near_one && poles.iter().any(|p| p.re > 0.0) {
            w.push(
                "the denominator's coefficients alternate in sign and its roots lie near the unit circle: \
                 these look like discrete-time (z-domain) coefficients, but [tf] is continuous (s-domain); \
                 for a discrete model give its sample time, tf.ts = T (s)"
                    .to_string(),
            );
        }
        // An angle output: a pole at s = 0 (θ = q/s) where a rate model has none.
        let scale = poles.iter().map(|p| p.norm()).fold(1.0, f64::max);
        if poles.iter().any(|p| p.norm() <= 1e-9 * scale) && !zero_at_origin {
            rate.push(
                "the model has a pole at s = 0: is its output the angle rather than the body rate? attune adds the \
                 integrator θ = q/s itself; give the rate model (moment -> rad/s)"
                    .to_string(),
            );
        }
    }
    if let Some(g) = tf {
        if let Some(spread) = pole_sensitivity(g) {
            w.push(format!(
                "the [tf] coefficients place the poles only to {spread:.1e} relative (a cluster of close poles): \
                 give the model as [zpk] (poles and zeros) to keep its accuracy"
            ));
        }
    }
    (w, rate)
}

/// How far the poles move, relatively, when the denominator's coefficients are perturbed by
/// 1e-13 relative (a few units of rounding); `Some` when it exceeds 1e-6.
fn pole_sensitivity(g: &TransferFunction) -> Option<f64> {
    let den = g.den();
    if den.len() < 4 {
        return None;
    }
    let p0 = g.poles().ok()?;
    let mut worst = 0.0f64;
    for sign in [1.0, -1.0] {
        let pert: Vec<f64> = den
            .iter()
            .enumerate()
            .map(|(i, c)| c * (1.0 + sign * 1e-13 * if i % 2 == 0 { 1.0 } else { -1.0 }))
            .collect();
        let p1 = crate::lti::poly::roots(&pert).ok()?;
        for p in &p0 {
            let d = p1.iter().map(|q| (q - p).norm()).fold(f64::INFINITY, f64::min);
            worst = worst.max(d / p.norm().max(f64::MIN_POSITIVE));
        }
    }
    (worst > 1e-6).then_some(worst)
}
