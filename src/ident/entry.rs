//! Where the excitation enters the loop, decided from the data: the rate setpoint or the
//! torque command.
//!
//! A sweep on the rate setpoint makes `r` exogenous; a sweep added to the command (on-board
//! system-identification and autotune modes) leaves `r` carrying only the attitude loop's
//! feedback, `r ≈ −K·θ` with `θ = ∫ω dt` the attitude and `K` the attitude gain. So the test is
//! how much of the setpoint's power, in the rate loop's band, that feedback explains: `r` and
//! `θ` are band-limited to [`TEST_BAND`] and `r ≈ aθ` is fitted by least squares. With `a < 0`
//! and at least [`FEEDBACK_SHARE`] of the power explained, `r` is feedback and the sweep entered
//! at the command. A setpoint sweep is close to orthogonal to its own attitude response above
//! the attitude loop's bandwidth (the attitude lags the rate by 90°), so it is explained little.
//!
//! The attitude loop must be proportional on the attitude error in hover, as in PX4's and
//! ArduPilot's attitude controllers (and the paper's cascade): an attitude law with integral
//! action or a feed-forward of the stick would lower the share.

use super::signals::{band_limited, Signals};

/// The band (rad/s) over which the feedback's share is measured: above the attitude
/// estimator's correction and the gusts, below the gyro noise.
pub const TEST_BAND: (f64, f64) = (3.0, 60.0);

/// The share of the setpoint's in-band power above which it is the attitude loop's feedback.
pub const FEEDBACK_SHARE: f64 = 0.8;

/// Where the sweep entered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Entry {
    /// Added to the rate setpoint (or upstream of it: stick, attitude target).
    Setpoint,
    /// Added to the torque command, downstream of the rate controller.
    Command,
}

impl Entry {
    /// `setpoint` or `command`.
    pub fn name(self) -> &'static str {
        match self {
            Entry::Setpoint => "setpoint",
            Entry::Command => "command",
        }
    }
}

/// The decision and its evidence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EntryEvidence {
    /// Where the sweep entered.
    pub entry: Entry,
    /// The share of the setpoint's in-band power that `−K·θ` explains (0 … 1).
    pub feedback_share: f64,
    /// The fitted attitude gain `K = −a` (1/s); meaningful when the share is high.
    pub attitude_gain: f64,
}

/// Decides where the excitation entered `sig`; `None` without a logged setpoint.
pub fn entry(sig: &Signals) -> Option<EntryEvidence> {
    let r = sig.r.as_ref()?;
    let mut theta = Vec::with_capacity(sig.len());
    let mut acc = 0.0;
    for (k, &w) in sig.y.iter().enumerate() {
        if k > 0 {
            acc += 0.5 * (w + sig.y[k - 1]) * sig.dt;
        }
        theta.push(acc);
    }
    let rb = band_limited(r, sig.dt, TEST_BAND);
    let tb = band_limited(&theta, sig.dt, TEST_BAND);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (rr, tt, rt) = (dot(&rb, &rb), dot(&tb, &tb), dot(&rb, &tb));
    let (share, a) = if rr > 0.0 && tt > 0.0 {
        let a = rt / tt;
        ((rt * rt / (rr * tt)).clamp(0.0, 1.0), a)
    } else {
        (0.0, 0.0)
    };
    let share = if a < 0.0 { share } else { 0.0 };
    let entry = if share >= FEEDBACK_SHARE { Entry::Command } else { Entry::Setpoint };
    Some(EntryEvidence { entry, feedback_share: share, attitude_gain: -a })
}
