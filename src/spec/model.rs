//! Model files: one LTI model per file, as `[tf]`, `[ss]` or `[zpk]`, or measured
//! frequency-response data as `[frd]`; optionally an `[uncertainty]` table that makes the file
//! describe a family of plants for robust tuning.
//!
//! ```toml
//! name = "pitch"            # optional
//! axis = "pitch"            # optional: roll, pitch or yaw
//! [tf]                      # or [ss] with a, b, c, d as arrays of rows, or [zpk], or [frd]
//! num = [700.0, 1567.0]     # descending powers of s
//! den = [0.08, 1.35, 9.07, 59.06]
//! delay = 0.005             # seconds, optional, >= 0
//!
//! [uncertainty]             # optional
//! gain = [0.8, 1.2]         # relative gain range
//! delay = [0.004, 0.012]    # delay range (s), replaces the model's delay
//! models = ["heavy.toml"]   # further plants (paths relative to this file)
//! samples = 3               # points per range for synthesis (corners included), >= 2
//! check_samples = 11        # points per range for the dense re-check
//! ```
//!
//! ```toml
//! [frd]
//! file = "pitch-frd.csv"    # omega_rad_s|freq_hz, mag_db, phase_deg[, coherence]
//! min_coherence = 0.6       # points below are dropped (default 0.6)
//! unstable_poles = 0        # of G(s): data cannot show them (default 0)
//! ```

use super::model_checks::{plausibility_warnings, pole_span, Form};
use super::{finite, parse_toml, positive};
use crate::error::SpecError;
use crate::lti::{StateSpace, TransferFunction, Zpk};
use nalgebra::DMatrix;

pub use crate::axis::Axis;

/// What the model's input is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InputKind {
    /// The autopilot's normalised moment command (PX4: −1 … 1), the default.
    Normalized,
    /// A physical torque in N·m; `nm_per_unit` is the torque that a normalised command of 1
    /// produces (needed to export gains to an autopilot that takes normalised commands).
    Torque {
        /// N·m per unit of normalised command, when known.
        nm_per_unit: Option<f64>,
    },
}

/// The LTI part of a model, in the form it was given.
#[derive(Clone, Debug, PartialEq)]
pub enum LtiModel {
    /// `[tf]`.
    Tf(TransferFunction),
    /// `[ss]`.
    Ss(StateSpace),
    /// `[zpk]` (kept with its transfer function).
    Zpk(Zpk, TransferFunction),
}

impl LtiModel {
    /// State-space form (delays kept).
    pub fn to_ss(&self) -> StateSpace {
        match self {
            LtiModel::Tf(g) => g.to_ss(),
            // Realised as sections, never through the expanded polynomials (the validation
            // at parse time is the same, so the fallback is never taken).
            LtiModel::Zpk(z, g) => z.to_ss().unwrap_or_else(|_| g.to_ss()),
            LtiModel::Ss(s) => s.clone(),
        }
    }
    /// Transfer-function form (SISO only).
    pub fn to_tf(&self) -> crate::Result<TransferFunction> {
        match self {
            LtiModel::Tf(g) | LtiModel::Zpk(_, g) => Ok(g.clone()),
            LtiModel::Ss(s) => TransferFunction::from_ss(s),
        }
    }
    /// The plant the tuning loops are built on (a SISO model only): the file's model converted
    /// into the domain type, so that the loop layer never reads file formats.
    pub fn to_plant(&self) -> crate::Result<crate::loops::AxisPlant> {
        let g = match self {
            LtiModel::Ss(s) if !s.is_siso() => {
                return Err(crate::Error::Dimension(format!(
                    "the tuning model must be single-axis (SISO), this one is {}x{}",
                    s.outputs(),
                    s.inputs()
                )))
            }
            other => other.to_tf()?,
        };
        crate::loops::AxisPlant::new(&g)
    }

    /// `tf`, `ss` or `zpk`.
    pub fn kind(&self) -> &'static str {
        match self {
            LtiModel::Tf(_) => "tf",
            LtiModel::Ss(_) => "ss",
            LtiModel::Zpk(..) => "zpk",
        }
    }
}

/// A reference to measured frequency-response data (`[frd]`); the binary reads the file.
#[derive(Clone, Debug, PartialEq)]
pub struct FrdRef {
    /// The CSV file, relative to the model file.
    pub file: String,
    /// Points with a lower coherence are dropped.
    pub min_coherence: f64,
    /// Unstable poles of `G(s)` (the Nyquist criterion needs them; data cannot show them).
    pub unstable_poles: usize,
}

/// The dynamics of a model file.
#[derive(Clone, Debug, PartialEq)]
pub enum Dynamics {
    /// A parametric LTI model.
    Lti(LtiModel),
    /// Measured data.
    Frd(FrdRef),
}

/// An `[uncertainty]` table: the model file describes a family of plants.
#[derive(Clone, Debug, PartialEq)]
pub struct Uncertainty {
    /// Relative gain range `[lo, hi]`.
    pub gain: Option<(f64, f64)>,
    /// Delay range `[lo, hi]` in seconds (replaces the model's delay).
    pub delay: Option<(f64, f64)>,
    /// Further model files (relative to this one).
    pub models: Vec<String>,
    /// Points per range for synthesis (corners included).
    pub samples: usize,
    /// Points per range for the dense re-check.
    pub check_samples: usize,
}

impl Uncertainty {
    /// The ranges, as the domain's robust tuning takes them.
    pub fn ranges(&self) -> crate::tuning::family::Ranges {
        crate::tuning::family::Ranges {
            gain: self.gain,
            delay: self.delay,
            samples: self.samples,
            check_samples: self.check_samples,
        }
    }
}

/// A parsed and validated model file.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Optional display name.
    pub name: Option<String>,
    /// Optional axis.
    pub axis: Option<Axis>,
    /// What the input is.
    pub input: InputKind,
    /// The dynamics.
    pub dynamics: Dynamics,
    /// The uncertainty, if the file describes a family.
    pub uncertainty: Option<Uncertainty>,
    /// Inputs that are valid but probably not what was meant for any LTI model (z-domain
    /// coefficients, coefficients that cannot place the poles): one line each, with the likely
    /// cause. None of them changes a result.
    pub warnings: Vec<String>,
    /// The same for a model read as a multirotor rate loop (moment → rad/s): no delay,
    /// milliseconds typed as seconds, an angle output.
    pub rate_warnings: Vec<String>,
    /// Which autopilot elements the model's response already contains (`includes = [...]`).
    pub includes: crate::autopilot::Included,
    /// Whose normalised torque the input is (`normalization = "px4"` or `"ardupilot"`): their
    /// mixers scale it differently (quad X roll/pitch: ±0.707 per motor in PX4's allocation,
    /// ±0.5 in ArduPilot's), so a model of one is about 3 dB off in the other's loop.
    pub normalization: Option<crate::autopilot::Autopilot>,
    /// The airframe (`frame = "quad-x"`): with it a model normalised for one autopilot is
    /// converted for the other's loop ([`crate::autopilot::Frame::conversion`]).
    pub frame: Option<crate::autopilot::Frame>,
    /// The sample time of a discrete `[tf]` (`tf.ts`), which was converted to the continuous
    /// model its zero-order-hold sampling reproduces.
    pub sample_time: Option<f64>,
    /// The `[identification]` table `tune identify` writes (provenance; not interpreted).
    pub identification: Option<toml::Table>,
}

impl Model {
    /// The parametric model, or an error for measured data.
    pub fn lti(&self) -> Result<&LtiModel, SpecError> {
        match &self.dynamics {
            Dynamics::Lti(l) => Ok(l),
            Dynamics::Frd(_) => Err(SpecError::new(
                "frd",
                "this model is measured frequency-response data; this needs a parametric model ([tf], [ss] or [zpk])",
            )),
        }
    }
}

use super::model_doc::*;

impl Model {
    /// Parses and validates a model document.
    pub fn parse(text: &str) -> Result<Model, SpecError> {
        let doc: ModelDoc = parse_toml(text)?;
        let given: Vec<&str> = [
            ("tf", doc.tf.is_some()),
            ("ss", doc.ss.is_some()),
            ("zpk", doc.zpk.is_some()),
            ("frd", doc.frd.is_some()),
        ]
        .into_iter()
        .filter(|x| x.1)
        .map(|x| x.0)
        .collect();
        if given.len() != 1 {
            let reason = if given.is_empty() {
                "no model: give exactly one of [tf], [ss], [zpk], [frd]".to_string()
            } else {
                format!("several models ([{}]): give exactly one of [tf], [ss], [zpk], [frd]", given.join("], ["))
            };
            return Err(SpecError::new("", reason));
        }
        let input = match doc.input.as_deref() {
            None | Some("normalized") | Some("normalised") => {
                if doc.torque_nm_per_unit.is_some() {
                    return Err(SpecError::new("torque_nm_per_unit", "only meaningful with input = \"torque\""));
                }
                InputKind::Normalized
            }
            Some("torque") => InputKind::Torque {
                nm_per_unit: doc
                    .torque_nm_per_unit
                    .map(|x| {
                        let x = positive("torque_nm_per_unit", x)?;
                        // From a 50 g whoop (about 1e-3 N·m per unit) to a heavy-lift octocopter
                        // (about 100): outside 1e-6 to 1e4 it is a unit or exponent slip.
                        if !(1e-6..=1e4).contains(&x) {
                            return Err(SpecError::new(
                                "torque_nm_per_unit",
                                format!(
                                    "{} N·m per unit of normalised command is outside 1e-6 to 1e4 (a multirotor's is \
                                     about 1e-3 to 100): check the unit and the exponent",
                                    crate::fmt_short(x, 3)
                                ),
                            ));
                        }
                        Ok(x)
                    })
                    .transpose()?,
            },
            Some(other) => {
                return Err(SpecError::new(
                    "input",
                    format!("unknown input kind `{other}`: use \"normalized\" or \"torque\""),
                ))
            }
        };
        let mut includes = crate::autopilot::Included::default();
        for (i, name) in doc.includes.iter().flatten().enumerate() {
            match name.as_str() {
                "gyro_filter" => includes.gyro_filter = true,
                "sampling" => includes.sampling = true,
                other => {
                    return Err(SpecError::new(
                        format!("includes[{i}]"),
                        format!("unknown element `{other}`: use \"gyro_filter\" and/or \"sampling\""),
                    ))
                }
            }
        }
        let normalization = match doc.normalization.as_deref() {
            None => None,
            Some("px4") => Some(crate::autopilot::Autopilot::Px4),
            Some("ardupilot") => Some(crate::autopilot::Autopilot::ArduPilot),
            Some(other) => {
                return Err(SpecError::new(
                    "normalization",
                    format!(
                    "unknown autopilot `{other}`: use \"px4\" or \"ardupilot\" (whose normalised torque the input is)"
                ),
                ))
            }
        };
        let frame = match doc.frame.as_deref() {
            None => None,
            Some("quad-x") => Some(crate::autopilot::Frame::QuadX),
            Some(other) => {
                return Err(SpecError::new(
                    "frame",
                    format!(
                    "unknown frame `{other}`: \"quad-x\" is the one whose mixers attune converts between (leave the \
                         key out for another airframe)"
                ),
                ))
            }
        };
        if normalization.is_some() && input != InputKind::Normalized {
            return Err(SpecError::new(
                "normalization",
                "only meaningful with a normalised input (not input = \"torque\")",
            ));
        }
        let identification = doc.identification;
        let unc = match doc.uncertainty {
            Some(u) => Some(uncertainty(u, doc.frd.is_some())?),
            None => None,
        };
        if let Some(f) = doc.frd {
            let file =
                f.file.ok_or_else(|| SpecError::new("frd.file", "missing: the CSV file of the measured response"))?;
            if file.trim().is_empty() {
                return Err(SpecError::new("frd.file", "is empty: give the CSV file of the measured response"));
            }
            let min_coherence = finite("frd.min_coherence", f.min_coherence.unwrap_or(0.6))?;
            if !(0.0..=1.0).contains(&min_coherence) {
                return Err(SpecError::new("frd.min_coherence", format!("{min_coherence} is outside [0, 1]")));
            }
            let up = f.unstable_poles.unwrap_or(0);
            if !(0..=100).contains(&up) {
                return Err(SpecError::new("frd.unstable_poles", format!("{up} must be a count in 0..=100")));
            }
            let r = FrdRef { file, min_coherence, unstable_poles: up as usize };
            return Ok(Model {
                name: doc.name,
                axis: doc.axis,
                input,
                dynamics: Dynamics::Frd(r),
                uncertainty: unc,
                warnings: Vec::new(),
                rate_warnings: Vec::new(),
                includes,
                normalization,
                frame,
                sample_time: None,
                identification,
            });
        }
        let delay_given;
        let mut sample_time = None;
        let lti = if let Some(tf) = doc.tf {
            let num = coefficients("tf.num", tf.num)?;
            let den = coefficients("tf.den", tf.den)?;
            if den.iter().all(|&x| x == 0.0) {
                return Err(SpecError::new("tf.den", "all coefficients are zero"));
            }
            delay_given = tf.delay.is_some() || tf.ts.is_some();
            let delay = delay_of("tf.delay", tf.delay)?;
            let g = match tf.ts {
                None => TransferFunction::new(num, den).map_err(|e| lti_err("tf.num", e))?,
                Some(ts) => {
                    let ts = positive("tf.ts", ts)?;
                    if !(1e-6..=1.0).contains(&ts) {
                        return Err(SpecError::new(
                            "tf.ts",
                            format!("{ts} s: a rate loop's sample time lies between 1 µs and 1 s"),
                        ));
                    }
                    sample_time = Some(ts);
                    let g = crate::lti::discrete::d2c_zoh(&num, &den, ts).map_err(|e| lti_err("tf.ts", e))?;
                    // The samples of delay in z join the stated continuous delay.
                    let total = g.delay() + delay;
                    TransferFunction::new(g.num().to_vec(), g.den().to_vec())
                        .and_then(|g| g.with_delay(total))
                        .map_err(|e| lti_err("tf.ts", e))?
                }
            };
            pole_span("tf.den", &g)?;
            let d = if sample_time.is_some() { g.delay() } else { delay };
            LtiModel::Tf(g.with_delay(d).map_err(|e| lti_err("tf.delay", e))?)
        } else if let Some(ss) = doc.ss {
            let a = matrix("ss.a", ss.a, None)?;
            if a.nrows() != a.ncols() {
                return Err(SpecError::new("ss.a", format!("is {}x{}, must be square", a.nrows(), a.ncols())));
            }
            let n = a.nrows();
            let b = matrix("ss.b", ss.b, None)?;
            let m = b.ncols();
            if b.nrows() != n {
                return Err(SpecError::new("ss.b", format!("has {} rows, a has {n}", b.nrows())));
            }
            let c = matrix("ss.c", ss.c, None)?;
            let p = c.nrows();
            if c.ncols() != n {
                return Err(SpecError::new("ss.c", format!("has {} columns, a has {n}", c.ncols())));
            }
            let d = match ss.d {
                Some(d) => matrix("ss.d", Some(d), Some((p, m)))?,
                None => DMatrix::zeros(p, m),
            };
            delay_given = ss.delay.is_some() || ss.input_delay.is_some() || ss.output_delay.is_some();
            let mut sys = StateSpace::new(a, b, c, d).map_err(|e| lti_err("ss", e))?;
            if ss.delay.is_some() && ss.input_delay.is_some() {
                return Err(SpecError::new("ss.delay", "give either delay or input_delay, not both"));
            }
            if let Some(t) = ss.delay {
                let t = delay_of("ss.delay", Some(t))?;
                sys = sys.with_input_delay(vec![t; m]).map_err(|e| lti_err("ss.delay", e))?;
            }
            if let Some(v) = ss.input_delay {
                for (i, &t) in v.iter().enumerate() {
                    delay_of(&format!("ss.input_delay[{i}]"), Some(t))?;
                }
                sys = sys.with_input_delay(v).map_err(|e| lti_err("ss.input_delay", e))?;
            }
            if let Some(v) = ss.output_delay {
                for (i, &t) in v.iter().enumerate() {
                    delay_of(&format!("ss.output_delay[{i}]"), Some(t))?;
                }
                sys = sys.with_output_delay(v).map_err(|e| lti_err("ss.output_delay", e))?;
            }
            LtiModel::Ss(sys)
        } else {
            let z = doc.zpk.expect("checked above");
            let zeros = roots("zpk.zeros", z.zeros, false)?;
            let poles = roots("zpk.poles", z.poles, true)?;
            let gain = finite("zpk.gain", z.gain.ok_or_else(|| SpecError::new("zpk.gain", "missing"))?)?;
            delay_given = z.delay.is_some();
            let delay = delay_of("zpk.delay", z.delay)?;
            let zpk = Zpk { zeros, poles, gain, delay };
            let g = zpk.to_tf().map_err(|e| lti_err("zpk", e))?;
            LtiModel::Zpk(zpk, g)
        };
        let delay = match &lti {
            LtiModel::Tf(g) | LtiModel::Zpk(_, g) => g.delay(),
            LtiModel::Ss(s) => s.input_delay().iter().chain(s.output_delay()).copied().fold(0.0, f64::max),
        };
        // The checks read poles: a state-space model's are its eigenvalues (converting it to a
        // transfer function only for them was half of `tune norm`'s time on a 16-state model).
        let (warnings, rate_warnings) = match &lti {
            LtiModel::Tf(g) => plausibility_warnings(delay, Some(Form::Tf(g)), delay_given),
            LtiModel::Zpk(_, g) => plausibility_warnings(delay, Some(Form::Zpk(g)), delay_given),
            LtiModel::Ss(s) => plausibility_warnings(delay, s.poles().ok().map(Form::Ss), delay_given),
        };
        Ok(Model {
            name: doc.name,
            axis: doc.axis,
            input,
            dynamics: Dynamics::Lti(lti),
            uncertainty: unc,
            warnings,
            rate_warnings,
            includes,
            normalization,
            frame,
            sample_time,
            identification,
        })
    }
}

fn uncertainty(doc: UncertaintyDoc, measured: bool) -> Result<Uncertainty, SpecError> {
    let gain = range("uncertainty.gain", doc.gain, true)?;
    let delay = range("uncertainty.delay", doc.delay, false)?;
    if measured && delay.is_some() {
        return Err(SpecError::new(
            "uncertainty.delay",
            "measured data carry their delay; a delay range needs a parametric model (give a gain range)",
        ));
    }
    let models = doc.models.unwrap_or_default();
    if gain.is_none() && delay.is_none() && models.is_empty() {
        return Err(SpecError::new("uncertainty", "empty: give gain, delay and/or models"));
    }
    let count = |key: &str, v: Option<i64>, default: i64, lo: i64, hi: i64| -> Result<usize, SpecError> {
        let n = v.unwrap_or(default);
        if !(lo..=hi).contains(&n) {
            return Err(SpecError::new(key, format!("{n} must be in {lo}..={hi}")));
        }
        Ok(n as usize)
    };
    let samples = count("uncertainty.samples", doc.samples, 3, 2, 21)?;
    let check_samples = count("uncertainty.check_samples", doc.check_samples, 11, samples as i64, 201)?;
    Ok(Uncertainty { gain, delay, models, samples, check_samples })
}

#[cfg(test)]
mod tests {
    #[test]
    fn regression_a_twelve_pole_cluster_in_tf_form_is_warned_about() {
        // (s + 1)^12 expanded: its roots move by ~1e-2 when the coefficients are rounded; the
        // review's 12-pole cluster came out 1.6 % low as [tf].
        let mut den = vec![1.0];
        for _ in 0..12 {
            den = crate::lti::poly::mul(&den, &[1.0, 1.0]);
        }
        let text = format!("[tf]\nnum = [1.0]\nden = {den:?}\ndelay = 0.005\n");
        let m = Model::parse(&text).unwrap();
        assert!(m.warnings.iter().any(|w| w.contains("[zpk]")), "{:?}", m.warnings);
        // A well-conditioned model is not warned about.
        let m =
            Model::parse("[tf]\nnum = [9216.69, 23244.8]\nden = [1.0, 20.8856, 110.458, 860.449]\ndelay = 0.0069\n")
                .unwrap();
        assert!(m.warnings.is_empty() && m.rate_warnings.is_empty(), "{:?}", m.warnings);
    }

    use super::*;

    fn err(text: &str) -> SpecError {
        Model::parse(text).unwrap_err()
    }

    #[test]
    fn parses_the_three_forms() {
        let m =
            Model::parse("name = \"p\"\n[tf]\nnum = [700.0, 1567.0]\nden = [0.08, 1.35, 9.07, 59.06]\ndelay = 0.005\n")
                .unwrap();
        assert_eq!(m.lti().unwrap().kind(), "tf");
        let m = Model::parse("[ss]\na = [[-1.0]]\nb = [[1.0]]\nc = [[2.0]]\nd = [[0.0]]\n").unwrap();
        assert_eq!(m.lti().unwrap().to_ss().order(), 1);
        let m = Model::parse("[zpk]\nzeros = [-2.0]\npoles = [[-1.0, 2.0], [-1.0, -2.0], -5.0]\ngain = 3.0\n").unwrap();
        assert_eq!(m.lti().unwrap().to_tf().unwrap().order(), 3);
    }

    #[test]
    fn errors_name_the_key() {
        let e = err("[tf]\nnmu = [1.0]\nden = [1.0, 1.0]\n");
        assert!(e.reason.contains("unknown field `nmu`"), "{e}");
        assert_eq!(e.key, "tf.nmu");
        let e = err("[tf]\nnum = [1.0]\nden = []\n");
        assert_eq!((e.key.as_str(), e.reason.as_str()), ("tf.den", "is empty"));
        let e = err("[tf]\nnum = [1.0]\n");
        assert_eq!(e.key, "tf.den");
        let e = err("[tf]\nnum = [1.0]\nden = [0.0, 0.0]\n");
        assert!(e.reason.contains("zero"));
        let e = err("[tf]\nnum = [1.0, 2.0, 3.0]\nden = [1.0, 1.0]\n");
        assert!(e.reason.contains("exceeds"), "{e}");
        let e = err("[tf]\nnum = [nan]\nden = [1.0, 1.0]\n");
        assert_eq!(e.key, "tf.num[0]");
        let e = err("[tf]\nnum = [1.0]\nden = [1.0, 1.0]\ndelay = -0.1\n");
        assert!(e.key == "tf.delay" && e.reason.contains("negative"));
        let e = err("[ss]\na = [[1.0, 2.0], [3.0]]\nb = [[1.0], [1.0]]\nc = [[1.0, 1.0]]\n");
        assert!(e.key == "ss.a[1]" && e.reason.contains("ragged"), "{e}");
        let e = err("[ss]\na = [[1.0]]\nb = [[1.0], [2.0]]\nc = [[1.0]]\n");
        assert_eq!(e.key, "ss.b");
        let e = err("[tf]\nnum = [1.0]\nden = [1.0]\n[ss]\na = [[1.0]]\nb = [[1.0]]\nc = [[1.0]]\n");
        assert!(e.reason.contains("exactly one"));
        let e = err("[tf\nnum = 1");
        assert!(e.reason.contains("line"), "{e}");
        let e = err("[tf]\nnum = \"x\"\nden = [1.0]\n");
        assert_eq!(e.key, "tf.num");
        assert!(!e.to_string().contains('\n'));
    }
}

/// The H∞ norm of a model file's LTI model, with the file's own form as the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelNorm {
    /// The norm, its peak and stability; `value` and `peak_rad_s` are the file's form's where
    /// it disagrees with the realisation.
    pub norm: crate::norm::HinfNorm,
    /// When the realisation's value differs from the file's own form's (beyond 1e-9): the
    /// realisation's value, what the form is, and why the realisation can be off.
    pub realisation_differs: Option<(f64, &'static str, &'static str)>,
}

impl LtiModel {
    /// `‖G‖∞` (delays ignored: they are all-pass). A `[zpk]` model's stability is its poles',
    /// exactly; where a realisation can be off (a cluster of lightly damped poles), the peak is
    /// evaluated again on the file's own form: a `[zpk]` model's product, a `[tf]` model's
    /// polynomials by compensated Horner, and that value is the one reported.
    pub fn hinf_norm(&self, opts: &crate::norm::HinfOptions) -> crate::Result<ModelNorm> {
        let opts = match self {
            LtiModel::Zpk(z, _) => crate::norm::HinfOptions { known_poles: Some(z.poles.clone()), ..opts.clone() },
            _ => opts.clone(),
        };
        let mut r = crate::norm::hinf_norm(&self.to_ss(), &opts)?;
        let hints: Vec<f64> = r.peak_rad_s.into_iter().collect();
        let reference = match self {
            LtiModel::Zpk(z, _) if r.stability.is_stable() => Some((
                crate::norm::zpk_peak(z.gain, &z.zeros, &z.poles, &hints),
                "product form",
                " (the realisation of these clustered poles is ill-conditioned)",
            )),
            LtiModel::Tf(g) if r.stability.is_stable() => Some((
                crate::norm::tf_peak(g.num(), g.den(), &g.poles().unwrap_or_default(), &hints),
                "polynomials (compensated evaluation)",
                "",
            )),
            _ => None,
        };
        let mut differs = None;
        if let Some(((v, w), what, why)) = reference {
            if v.is_finite() && (v - r.value).abs() > 1e-9 * v.max(r.value) {
                differs = Some((r.value, what, why));
                r.value = v;
                r.peak_rad_s = Some(w);
            }
        }
        Ok(ModelNorm { norm: r, realisation_differs: differs })
    }
}
