//! `attune._attune`: the Python face of the attune library (PyO3). Models are built as the
//! model files describe them and validated by the same parser, so that a model from Python and
//! one from a file are the same thing; every computation is the library's, run without the GIL.
//! Library errors become Python exceptions (`ValueError` for bad input, `attune.Infeasible`,
//! `attune.NotIdentifiable`, `attune.AttuneError` for numerical failures); nothing panics
//! across the boundary (a panic becomes `pyo3_runtime.PanicException`).

use attune::arch::{Arch, Gains};
use attune::spec::{LtiModel, Requirement};
use attune::tuning::{Loop, Outcome, Setup, TuneOptions};
use num_complex::Complex64;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use std::collections::HashMap;

pyo3::create_exception!(attune, AttuneError, PyException, "A numerical failure in attune.");
pyo3::create_exception!(attune, Infeasible, AttuneError, "No feasible, stabilising gains: the reason says why.");
pyo3::create_exception!(
    attune,
    NotIdentifiable,
    AttuneError,
    "The data cannot support a model: the reason says what to fly."
);

/// A library error as a Python exception: bad input is a `ValueError`.
fn py_err(e: attune::Error) -> PyErr {
    match e {
        attune::Error::Linalg(_) => AttuneError::new_err(e.to_string()),
        attune::Error::Infeasible(m) => Infeasible::new_err(m),
        other => PyValueError::new_err(other.reason()),
    }
}

fn spec_err(e: attune::SpecError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A single-axis LTI model: `[tf]`, `[ss]` or `[zpk]`, with an optional delay.
#[pyclass(name = "Model", module = "attune", frozen)]
#[derive(Clone)]
struct Model {
    inner: attune::spec::Model,
    text: String,
    /// The file it was read from: an `[uncertainty]` table's `models` are relative to it.
    path: Option<std::path::PathBuf>,
}

impl Model {
    fn parse(text: String) -> PyResult<Model> {
        let inner = attune::spec::Model::parse(&text).map_err(spec_err)?;
        inner.lti().map_err(spec_err)?;
        Ok(Model { inner, text, path: None })
    }

    fn lti(&self) -> &LtiModel {
        self.inner.lti().expect("checked when built")
    }

    fn plant(&self) -> PyResult<attune::loops::AxisPlant> {
        self.lti().to_plant().map_err(py_err)
    }
}

#[pymethods]
impl Model {
    /// `tf`, `ss` or `zpk`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.lti().kind()
    }

    /// The delay (s).
    #[getter]
    fn delay(&self) -> f64 {
        self.lti().to_ss().input_delay().iter().copied().fold(0.0, f64::max)
    }

    /// Warnings the model file's checks gave (valid, but probably not what was meant).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.iter().chain(&self.inner.rate_warnings).cloned().collect()
    }

    /// The model as a model file (what `tune` reads).
    fn to_toml(&self) -> String {
        self.text.clone()
    }

    /// `(num, den)` in descending powers of s (single-input, single-output models).
    fn tfdata(&self) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let g = self.lti().to_tf().map_err(py_err)?;
        Ok((g.num().to_vec(), g.den().to_vec()))
    }

    /// `(A, B, C, D)` as arrays.
    #[allow(clippy::type_complexity)]
    fn ssdata<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let s = self.lti().to_ss();
        let m = |x: &nalgebra::DMatrix<f64>| -> PyResult<Bound<'py, PyArray2<f64>>> {
            let rows: Vec<Vec<f64>> = (0..x.nrows()).map(|i| x.row(i).iter().copied().collect()).collect();
            if rows.is_empty() {
                return Ok(numpy::ndarray::Array2::<f64>::zeros((0, x.ncols())).into_pyarray(py));
            }
            PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
        };
        Ok((m(s.a())?, m(s.b())?, m(s.c())?, m(s.d())?))
    }

    /// `G(jω)` at the frequencies `omega` (rad/s), the delay included.
    fn frequency_response<'py>(
        &self,
        py: Python<'py>,
        omega: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<Complex64>>> {
        let w = values(&omega);
        let g = self.lti().to_tf().map_err(py_err)?;
        let out: Vec<Complex64> = py.detach(|| w.iter().map(|&w| g.freqresp(w)).collect());
        Ok(out.into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!("attune.Model({}, delay={})", self.kind(), self.delay())
    }
}

fn list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ")
}

fn header(delay: f64) -> PyResult<String> {
    if !delay.is_finite() || delay < 0.0 {
        return Err(PyValueError::new_err(format!("delay = {delay}: must be a finite number of seconds >= 0")));
    }
    Ok(format!("delay = {delay:?}\n"))
}

/// A transfer function `num(s)/den(s) · e^{−s·delay}`, coefficients in descending powers of s.
///
/// >>> import attune
/// >>> attune.tf([2.0], [1.0, 3.0], delay=0.005)
/// attune.Model(tf, delay=0.005)
#[pyfunction]
#[pyo3(signature = (num, den, delay = 0.0))]
fn tf(num: Vec<f64>, den: Vec<f64>, delay: f64) -> PyResult<Model> {
    Model::parse(format!("[tf]\nnum = [{}]\nden = [{}]\n{}", list(&num), list(&den), header(delay)?))
}

fn complex_list(v: &[Complex64]) -> String {
    v.iter()
        .map(|z| if z.im == 0.0 { format!("{:?}", z.re) } else { format!("[{:?}, {:?}]", z.re, z.im) })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A zero-pole-gain model `k Π(s − z)/Π(s − p) · e^{−s·delay}`; complex zeros and poles come in
/// conjugate pairs.
///
/// >>> import attune
/// >>> attune.zpk([-2.0], [-1 + 3j, -1 - 3j, -10.0], 20.0).tfdata()[1]
/// [1.0, 12.0, 30.0, 100.0]
#[pyfunction]
#[pyo3(signature = (zeros, poles, gain, delay = 0.0))]
fn zpk(zeros: Vec<Complex64>, poles: Vec<Complex64>, gain: f64, delay: f64) -> PyResult<Model> {
    Model::parse(format!(
        "[zpk]\nzeros = [{}]\npoles = [{}]\ngain = {gain:?}\n{}",
        complex_list(&zeros),
        complex_list(&poles),
        header(delay)?
    ))
}

fn matrix(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<String> {
    let v = a.as_array();
    let rows: Vec<String> = v.rows().into_iter().map(|r| format!("[{}]", list(&r.to_vec()))).collect();
    if a.shape()[0] == 0 {
        return Ok(format!("{name} = []\n"));
    }
    Ok(format!("{name} = [{}]\n", rows.join(", ")))
}

/// A state-space model `x' = Ax + Bu, y = Cx + Du` (input delay `delay`), SISO or MIMO.
///
/// >>> import attune, numpy as np
/// >>> attune.ss(np.array([[-1.0]]), np.array([[1.0]]), np.array([[2.0]]), np.array([[0.0]])).kind
/// 'ss'
#[pyfunction]
#[pyo3(signature = (a, b, c, d, delay = 0.0))]
fn ss(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    c: PyReadonlyArray2<'_, f64>,
    d: PyReadonlyArray2<'_, f64>,
    delay: f64,
) -> PyResult<Model> {
    Model::parse(format!(
        "[ss]\n{}{}{}{}{}",
        matrix("a", &a)?,
        matrix("b", &b)?,
        matrix("c", &c)?,
        matrix("d", &d)?,
        header(delay)?
    ))
}

/// Reads a model file (what `tune` reads).
///
/// >>> import attune, tempfile, os
/// >>> path = os.path.join(tempfile.mkdtemp(), "m.toml")
/// >>> _ = open(path, "w").write(attune.tf([2.0], [1.0, 3.0]).to_toml())
/// >>> attune.load_model(path).tfdata()
/// ([2.0], [1.0, 3.0])
#[pyfunction]
fn load_model(path: std::path::PathBuf) -> PyResult<Model> {
    let text = std::fs::read_to_string(&path)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display())))?;
    let inner =
        attune::spec::Model::parse(&text).map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    inner.lti().map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    Ok(Model { inner, text, path: Some(path) })
}

/// `(‖G‖∞, peak frequency in rad/s or None)`: ∞ when the model is unstable; delays are ignored
/// (all-pass). Certified by the Hamiltonian test, the peak refined, and for a `zpk` or `tf`
/// model checked on its own form.
///
/// >>> import attune
/// >>> value, peak = attune.hinf_norm(attune.tf([1.0], [1.0, 0.2, 1.0]))
/// >>> round(value, 6), round(peak, 6)
/// (5.025189, 0.989949)
#[pyfunction]
fn hinf_norm(py: Python<'_>, model: &Model) -> PyResult<(f64, Option<f64>)> {
    let lti = model.lti().clone();
    let r = py.detach(|| lti.hinf_norm(&attune::norm::HinfOptions::default())).map_err(py_err)?;
    Ok((r.norm.value, r.norm.peak_rad_s))
}

fn requirement(req: &str) -> PyResult<Requirement> {
    if let Some(r) = Requirement::builtin(req) {
        return Ok(r);
    }
    let text = std::fs::read_to_string(req).map_err(|_| {
        PyValueError::new_err(format!("req = {req:?}: neither a shipped requirement (hbw, lbw) nor a readable file"))
    })?;
    Requirement::parse(&text, req).map_err(|e| PyValueError::new_err(format!("{req}: {e}")))
}

fn arch_of(arch: &str) -> PyResult<Arch> {
    Arch::parse(arch).ok_or_else(|| PyValueError::new_err(format!("arch = {arch:?}: cascade or pi")))
}

/// The loop: the paper's, or an autopilot's (`px4`, `px4@1.15`, `ardupilot`) with its
/// defaults and `params` (NAME → value).
fn loop_of(
    arch: Arch,
    model: &Model,
    autopilot: Option<&str>,
    params: &HashMap<String, f64>,
    axis: Option<&str>,
) -> PyResult<Loop> {
    let Some(name) = autopilot else {
        if !params.is_empty() {
            return Err(PyValueError::new_err("params apply to an autopilot's loop: give autopilot too"));
        }
        return Loop::paper(arch, None).map_err(py_err);
    };
    let spec = attune::autopilot::ProfileSpec::parse(name).map_err(py_err)?;
    let axis = match axis {
        Some(a) => attune::spec::Axis::ALL
            .into_iter()
            .find(|x| x.name() == a)
            .ok_or_else(|| PyValueError::new_err(format!("axis = {a:?}: roll, pitch or yaw")))?,
        None => model.inner.axis.ok_or_else(|| {
            PyValueError::new_err("an autopilot's parameters differ per axis: give axis (roll, pitch or yaw)")
        })?,
    };
    let mut profile = attune::autopilot::Profile::new(spec, axis);
    let mut names: Vec<&String> = params.keys().collect();
    names.sort();
    for n in names {
        profile.set(n, params[n]).map_err(py_err)?;
    }
    let lm = profile.loop_model(model.inner.includes).map_err(py_err)?;
    Ok(Loop::Autopilot(attune::tuning::AutopilotLoop::new(&lm).map_err(py_err)?))
}

/// A design: its gains and everything the report says of them.
#[pyclass(module = "attune", frozen)]
struct Design {
    gains: Vec<(&'static str, f64)>,
    /// `J_S`, `J_R` certified on the Padé model, and with the exact delay.
    #[pyo3(get)]
    js: f64,
    #[pyo3(get)]
    jr: f64,
    #[pyo3(get)]
    js_exact: f64,
    #[pyo3(get)]
    jr_exact: f64,
    /// ω_DRB and ω_T (rad/s), None when there is no crossing.
    #[pyo3(get)]
    drb_rad_s: Option<f64>,
    #[pyo3(get)]
    omega_t_rad_s: Option<f64>,
    #[pyo3(get)]
    gain_margin_db: Option<f64>,
    #[pyo3(get)]
    phase_margin_deg: Option<f64>,
    /// `met`, `not-met`, `infeasible` or `unstable`.
    #[pyo3(get)]
    outcome: &'static str,
    #[pyo3(get)]
    stable: bool,
    /// With `robust=True`: the worst `J_S` and `J_R` over the family, its members and ranges
    /// (the synthesis members, the dense re-check and the worst-case search between them).
    #[pyo3(get)]
    robust: Option<HashMap<String, f64>>,
    arch: Arch,
    plant: attune::loops::AxisPlant,
    law: attune::arch::ControlLaw,
    values: [f64; 4],
    pade: usize,
}

fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Met => "met",
        Outcome::NotMet => "not-met",
        Outcome::Infeasible => "infeasible",
        Outcome::Unstable => "unstable",
    }
}

fn design(a: &attune::tuning::Analysis, outcome: Outcome, problem: &attune::tuning::Problem) -> Design {
    Design {
        gains: a.gains.named(),
        js: a.js,
        jr: a.jr,
        js_exact: a.js_exact,
        jr_exact: a.jr_exact,
        drb_rad_s: a.metrics.drb_rad_s,
        omega_t_rad_s: a.metrics.omega_t_rad_s,
        gain_margin_db: a.metrics.gain_margin_db,
        phase_margin_deg: a.metrics.phase_margin_deg,
        outcome: outcome_name(outcome),
        stable: a.stable,
        robust: None,
        arch: a.gains.arch,
        plant: problem.plant.clone(),
        law: problem.law,
        values: a.gains.values,
        pade: problem.pade,
    }
}

#[pymethods]
impl Design {
    /// The gains by name, in the law's order (`kp, ki, kd, kr`; `kr, kw, ki, kwi`).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let d = pyo3::types::PyDict::new(py);
        for (n, v) in &self.gains {
            d.set_item(n, v)?;
        }
        Ok(d)
    }

    /// The law: `cascade` or `pi`.
    #[getter]
    fn arch(&self) -> &'static str {
        self.arch.name()
    }

    /// The report, as text.
    fn report(&self) -> String {
        let g: Vec<String> =
            self.arch.gain_names().iter().zip(self.values).map(|(n, v)| format!("{n} = {v:.6}")).collect();
        let opt = |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.4} {unit}"));
        format!(
            "{} law: {}\nJ_S {:.6}  J_R {:.6} (Padé order {}); exact delay: J_S {:.6}  J_R {:.6}\nω_DRB {}  ω_T {}  \
             gain margin {}  phase margin {}\noutcome {}\n",
            self.arch.name(),
            g.join(", "),
            self.js,
            self.jr,
            self.pade,
            self.js_exact,
            self.jr_exact,
            opt(self.drb_rad_s, "rad/s"),
            opt(self.omega_t_rad_s, "rad/s"),
            opt(self.gain_margin_db, "dB"),
            opt(self.phase_margin_deg, "deg"),
            self.outcome
        )
    }

    /// `(omega, S, T, R)`: the loop's sensitivity, complementary sensitivity and control
    /// sensitivity at `n` log-spaced frequencies in `[lo, hi]` rad/s (exact delay).
    #[pyo3(signature = (lo = 0.01, hi = 1000.0, n = 400))]
    #[allow(clippy::type_complexity)]
    fn frequency_response<'py>(
        &self,
        py: Python<'py>,
        lo: f64,
        hi: f64,
        n: usize,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<Complex64>>,
        Bound<'py, PyArray1<Complex64>>,
        Bound<'py, PyArray1<Complex64>>,
    )> {
        if !(lo > 0.0 && hi > lo && n >= 2) {
            return Err(PyValueError::new_err("need 0 < lo < hi and n >= 2"));
        }
        let (plant, law, g) = (self.plant.clone(), self.law, self.values);
        let c = py.detach(|| attune::response::frequency_curves(&plant, &law, &g, lo, hi, n)).map_err(py_err)?;
        Ok((c.omega.into_pyarray(py), c.sens.into_pyarray(py), c.comp.into_pyarray(py), c.ctrl.into_pyarray(py)))
    }

    /// `(t, reference, theta)`: the response to a unit step of the angle reference filtered by
    /// `F_θ(s)` (ω_n, ξ), for `t_end` seconds every `dt`.
    #[pyo3(signature = (t_end = 3.0, dt = 0.001, omega_n = 10.0, xi = 1.0))]
    #[allow(clippy::type_complexity)]
    fn step_response<'py>(
        &self,
        py: Python<'py>,
        t_end: f64,
        dt: f64,
        omega_n: f64,
        xi: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        if !(t_end > 0.0 && dt > 0.0 && t_end / dt <= 1e7) {
            return Err(PyValueError::new_err("need t_end > 0, dt > 0 and at most 1e7 steps"));
        }
        let (plant, law, g, pade) = (self.plant.clone(), self.law, self.values, self.pade);
        let r = py
            .detach(|| attune::response::filtered_step(&plant, &law, &g, pade, omega_n, xi, t_end, dt))
            .map_err(py_err)?;
        Ok((r.t.into_pyarray(py), r.reference.into_pyarray(py), r.theta.into_pyarray(py)))
    }

    fn __repr__(&self) -> String {
        format!("attune.Design({}, J_S={:.4}, J_R={:.4}, {})", self.arch.name(), self.js, self.jr, self.outcome)
    }
}

/// Tunes the gains of `arch` on `model` for the requirement `req` (`hbw`, `lbw` or a file):
/// min J_S s.t. J_R ≤ 1, made feasible on the exact delay. Raises `attune.Infeasible` when no
/// start is stabilising and feasible. `autopilot` (`px4`, `px4@1.15`, `ardupilot`) tunes in its
/// loop, with `params` (NAME → value) over the release's defaults. `robust=True` tunes one gain
/// set for the family that the model's `[uncertainty]` table describes; `Design.robust` then
/// holds the worst case over it.
///
/// >>> import attune
/// >>> g = attune.tf([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449], delay=0.006943)
/// >>> d = attune.tune(g, req="hbw", arch="cascade")
/// >>> d.outcome, round(d.js, 4), list(d.gains)
/// ('met', 0.8933, ['kp', 'ki', 'kd', 'kr'])
#[pyfunction]
#[pyo3(signature = (model, req = "hbw", arch = "cascade", autopilot = None, params = None, axis = None, starts = 8, seed = 1, fix = None, robust = false))]
#[allow(clippy::too_many_arguments)]
fn tune(
    py: Python<'_>,
    model: &Model,
    req: &str,
    arch: &str,
    autopilot: Option<&str>,
    params: Option<HashMap<String, f64>>,
    axis: Option<&str>,
    starts: usize,
    seed: u64,
    fix: Option<HashMap<String, f64>>,
    robust: bool,
) -> PyResult<Design> {
    let arch = arch_of(arch)?;
    let req = requirement(req)?;
    if !(1..=10_000).contains(&starts) {
        return Err(PyValueError::new_err(format!("starts = {starts}: 1 to 10000")));
    }
    let mut opts = TuneOptions { starts, seed, ..TuneOptions::default() };
    for (name, v) in fix.unwrap_or_default() {
        let i = arch
            .gain_index(&name)
            .ok_or_else(|| PyValueError::new_err(format!("fix: `{name}` is not a gain of the {} law", arch.name())))?;
        if !(v.is_finite() && v >= 0.0) {
            return Err(PyValueError::new_err(format!("fix: {name} = {v} must be finite and >= 0")));
        }
        opts.fixed[i] = Some(v);
    }
    let lp = loop_of(arch, model, autopilot, &params.unwrap_or_default(), axis)?;
    let mut setup = Setup::new(model.plant()?, lp, req.ws, req.wr, attune::tuning::DEFAULT_PADE);
    setup.disk_alpha_min = req.disk_alpha_min;
    let problem = setup.problem().map_err(py_err)?;
    if robust {
        return tune_robust(py, model, setup, problem, &opts);
    }
    let (used, res) = py.detach(|| attune::tuning::tune::tune_exact_delay(&problem, &opts)).map_err(py_err)?;
    let problem = used.unwrap_or(problem);
    let outcome = res.outcome();
    if outcome == Outcome::Infeasible || outcome == Outcome::Unstable {
        return Err(Infeasible::new_err(format!(
            "no feasible, stabilising gains: {} of {} starts were feasible; the least infeasible design has J_R {:.4} \
             (exact delay {:.4}); relax W_R or lower the bandwidth",
            res.feasible_starts, starts, res.analysis.jr, res.analysis.jr_exact
        )));
    }
    Ok(design(&res.analysis, outcome, &problem))
}

/// One gain set for the family of `model`'s `[uncertainty]` table (`tune --robust`).
fn tune_robust(
    py: Python<'_>,
    model: &Model,
    setup: Setup,
    problem: attune::tuning::Problem,
    opts: &TuneOptions,
) -> PyResult<Design> {
    let unc = model.inner.uncertainty.clone().ok_or_else(|| {
        PyValueError::new_err(
            "robust=True needs an [uncertainty] table in the model (gain = [lo, hi], delay = [lo, hi])",
        )
    })?;
    let mut bases = vec![("nominal".to_string(), model.plant()?)];
    for m in &unc.models {
        let Some(dir) = model.path.as_ref().map(|p| p.parent().unwrap_or(std::path::Path::new("")).to_path_buf())
        else {
            return Err(PyValueError::new_err(format!(
                "the [uncertainty] table lists the model {m}, relative to a file: read the model with load_model"
            )));
        };
        let member = load_model(dir.join(m))?;
        if member.inner.uncertainty.is_some() {
            return Err(PyValueError::new_err(format!("{m}: a member model cannot carry its own [uncertainty]")));
        }
        bases.push((m.clone(), member.plant()?));
    }
    let family = attune::tuning::family::Family { bases: &bases, ranges: unc.ranges(), setup };
    let res = py.detach(|| attune::tuning::robust::tune_robust(&family, opts)).map_err(py_err)?;
    let outcome = attune::tuning::robust::robust_outcome(&res.members, &res.check);
    if !res.feasible || outcome == Outcome::Infeasible || outcome == Outcome::Unstable {
        return Err(Infeasible::new_err(format!(
            "no gain set keeps every member of the family stable with J_R <= 1 (best worst case: J_R = {:.6}, over {} \
             members and the ranges)",
            res.check.worst_jr.max(res.worst_jr),
            res.members.len()
        )));
    }
    let a = py.detach(|| attune::tuning::analyze(&problem, &res.gains)).map_err(py_err)?;
    let mut d = design(&a, outcome, &problem);
    d.robust = Some(HashMap::from([
        ("worst_js".to_string(), res.check.worst_js.max(res.worst_js)),
        ("worst_jr".to_string(), res.check.worst_jr.max(res.worst_jr)),
        ("members".to_string(), res.members.len() as f64),
        ("checked".to_string(), res.check.members as f64),
        // W_R was scaled by this so that J_R <= 1 holds as the autopilot samples the loop (1: not).
        ("wr_factor".to_string(), res.wr_factor),
        // The Padé order the family was tuned with (raised for the exact delay over the ranges).
        ("pade".to_string(), res.pade as f64),
    ]));
    d.pade = res.pade;
    Ok(d)
}

/// The report of given `gains` (a dict: kp, ki, kd, kr for the cascade) on `model`.
///
/// >>> import attune
/// >>> g = attune.tf([9216.69, 23244.8], [1.0, 20.8856, 110.458, 860.449], delay=0.006943)
/// >>> a = attune.analyze(g, {"kp": 0.142, "ki": 0.287, "kd": 0.00263, "kr": 12.5}, req="hbw")
/// >>> round(a.drb_rad_s, 2), a.outcome
/// (9.96, 'not-met')
#[pyfunction]
#[pyo3(signature = (model, gains, req = "hbw", arch = "cascade", autopilot = None, params = None, axis = None))]
#[allow(clippy::too_many_arguments)]
fn analyze(
    py: Python<'_>,
    model: &Model,
    gains: HashMap<String, f64>,
    req: &str,
    arch: &str,
    autopilot: Option<&str>,
    params: Option<HashMap<String, f64>>,
    axis: Option<&str>,
) -> PyResult<Design> {
    let arch = arch_of(arch)?;
    let req = requirement(req)?;
    let mut values = [f64::NAN; 4];
    for (name, v) in &gains {
        let i = arch.gain_index(name).ok_or_else(|| {
            PyValueError::new_err(format!("gains: `{name}` is not a gain of the {} law", arch.name()))
        })?;
        values[i] = *v;
    }
    if let Some(i) = values.iter().position(|v| v.is_nan()) {
        return Err(PyValueError::new_err(format!("gains: {} is missing", arch.gain_names()[i])));
    }
    let g = Gains::new(arch, values).map_err(py_err)?;
    let lp = loop_of(arch, model, autopilot, &params.unwrap_or_default(), axis)?;
    let mut setup = Setup::new(model.plant()?, lp, req.ws, req.wr, attune::tuning::DEFAULT_PADE);
    setup.disk_alpha_min = req.disk_alpha_min;
    let problem = setup.problem().map_err(py_err)?;
    let a = py.detach(|| attune::tuning::analyze(&problem, &g)).map_err(py_err)?;
    Ok(design(&a, a.outcome(), &problem))
}

/// An identification: the model, the measured response, the band, the verdict.
#[pyclass(module = "attune", frozen)]
struct Identification {
    /// The model (None when the data cannot support one: `identify` then raises).
    #[pyo3(get)]
    model: Option<Model>,
    /// `NP/NZ`.
    #[pyo3(get)]
    order: Option<String>,
    /// `closed-loop`, `direct` or `injection`.
    #[pyo3(get)]
    method: &'static str,
    #[pyo3(get)]
    band_rad_s: Option<(f64, f64)>,
    #[pyo3(get)]
    verdict: String,
    #[pyo3(get)]
    warnings: Vec<String>,
    #[pyo3(get)]
    vaf_percent: Option<f64>,
    omega: Vec<f64>,
    g: Vec<Complex64>,
    coherence: Vec<f64>,
}

#[pymethods]
impl Identification {
    /// `(omega, G, coherence)`: the measured frequency response.
    #[allow(clippy::type_complexity)]
    fn frequency_response<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<Complex64>>, Bound<'py, PyArray1<f64>>) {
        (self.omega.clone().into_pyarray(py), self.g.clone().into_pyarray(py), self.coherence.clone().into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!("attune.Identification({}, {})", self.order.as_deref().unwrap_or("no model"), self.verdict)
    }
}

/// The values of a 1-D array: one copy (the library's series own their data), from any
/// layout (a column of a 2-D array is strided).
fn values(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_slice().map(|s| s.to_vec()).unwrap_or_else(|_| a.as_array().to_vec())
}

fn series(name: &str, t: &[f64], v: &[f64]) -> PyResult<attune::ident::Series> {
    attune::ident::Series::new(t.to_vec(), v.to_vec())
        .map_err(|e| PyValueError::new_err(format!("{name}: {}", e.reason())))
}

/// Identifies a rate model from a flight's time records: `t` (s), `u` the torque command, `y`
/// the rate (rad/s), `r` the rate setpoint (the instrument of a setpoint sweep), `d` a logged
/// injection. Options as `tune identify`'s: `band` (lo, hi) rad/s, `order` "NP/NZ", `delay` (s).
/// Raises `attune.NotIdentifiable` with what to fly when the data cannot support a model.
///
/// >>> import attune, numpy as np
/// >>> t = np.arange(0, 10, 0.001)
/// >>> try:
/// ...     attune.identify(t, 0 * t, 0 * t)
/// ... except attune.NotIdentifiable as e:
/// ...     print("refused")
/// refused
#[pyfunction]
#[pyo3(signature = (t, u, y, r = None, d = None, band = None, order = None, delay = None))]
#[allow(clippy::too_many_arguments)]
fn identify(
    py: Python<'_>,
    t: PyReadonlyArray1<'_, f64>,
    u: PyReadonlyArray1<'_, f64>,
    y: PyReadonlyArray1<'_, f64>,
    r: Option<PyReadonlyArray1<'_, f64>>,
    d: Option<PyReadonlyArray1<'_, f64>>,
    band: Option<(f64, f64)>,
    order: Option<&str>,
    delay: Option<f64>,
) -> PyResult<Identification> {
    let t = values(&t);
    let (us, ys) = (series("u", &t, &values(&u))?, series("y", &t, &values(&y))?);
    let instrument = match (d, r) {
        (Some(d), _) => Some((series("d", &t, &values(&d))?, true)),
        (None, Some(r)) => Some((series("r", &t, &values(&r))?, false)),
        (None, None) => None,
    };
    let mut opts = attune::ident::IdentifyOptions { band, ..Default::default() };
    if let Some(o) = order {
        let (p, z) =
            o.split_once('/').ok_or_else(|| PyValueError::new_err(format!("order = {o:?}: NP/NZ, e.g. 3/1")))?;
        let (p, z) = (
            p.trim().parse().map_err(|_| PyValueError::new_err(format!("order = {o:?}")))?,
            z.trim().parse().map_err(|_| PyValueError::new_err(format!("order = {o:?}")))?,
        );
        opts.order = Some(attune::ident::Order { poles: p, zeros: z });
    }
    if let Some(tau) = delay {
        opts.delay = attune::ident::DelaySpec::Fixed(tau);
    }
    if instrument.as_ref().is_some_and(|(_, inj)| *inj) {
        opts.excitation = attune::ident::Excitation::Injection;
    }
    let id = py
        .detach(|| -> attune::Result<attune::ident::Identification> {
            let (sig, _) = attune::ident::uniform(
                &us,
                &ys,
                instrument.as_ref().map(|(s, _)| s),
                f64::NEG_INFINITY,
                f64::INFINITY,
            )?;
            attune::ident::identify(&sig, &opts)
        })
        .map_err(py_err)?;
    if let Some(why) = &id.unsupported {
        return Err(NotIdentifiable::new_err(why.message()));
    }
    let model = match &id.model {
        Some(m) => {
            let g = &m.model;
            Some(tf(g.num().to_vec(), g.den().to_vec(), g.delay())?)
        }
        None => None,
    };
    Ok(Identification {
        model,
        order: id.model.as_ref().map(|m| format!("{}/{}", m.order.poles, m.order.zeros)),
        method: id.method.name(),
        band_rad_s: id.band,
        verdict: id.verdict.text(),
        warnings: id.warnings.clone(),
        vaf_percent: id.vaf_percent,
        omega: id.frd.iter().map(|p| p.omega).collect(),
        g: id.frd.iter().map(|p| p.g).collect(),
        coherence: id.frd.iter().map(|p| p.coherence).collect(),
    })
}

#[pymodule]
fn _attune(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("AttuneError", m.py().get_type::<AttuneError>())?;
    m.add("Infeasible", m.py().get_type::<Infeasible>())?;
    m.add("NotIdentifiable", m.py().get_type::<NotIdentifiable>())?;
    m.add_class::<Model>()?;
    m.add_class::<Design>()?;
    m.add_class::<Identification>()?;
    m.add_function(wrap_pyfunction!(tf, m)?)?;
    m.add_function(wrap_pyfunction!(zpk, m)?)?;
    m.add_function(wrap_pyfunction!(ss, m)?)?;
    m.add_function(wrap_pyfunction!(load_model, m)?)?;
    m.add_function(wrap_pyfunction!(hinf_norm, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
