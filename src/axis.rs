//! The body axes (a domain type: the file formats in [`crate::spec`] read it, the autopilot
//! profiles map it to parameter names).

use serde::Deserialize;

/// Which body axis a single-axis model describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Body axis 1.
    Roll,
    /// Body axis 2.
    Pitch,
    /// Body axis 3.
    Yaw,
}

impl Axis {
    /// All axes in body order.
    pub const ALL: [Axis; 3] = [Axis::Roll, Axis::Pitch, Axis::Yaw];
    /// 0, 1, 2.
    pub fn index(self) -> usize {
        match self {
            Axis::Roll => 0,
            Axis::Pitch => 1,
            Axis::Yaw => 2,
        }
    }
    /// `roll`, `pitch`, `yaw`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Roll => "roll",
            Axis::Pitch => "pitch",
            Axis::Yaw => "yaw",
        }
    }
}
