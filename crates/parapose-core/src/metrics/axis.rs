//! The metrics of one axis and of a whole pose, with their stable names.

/// Number of pose axes: `x, y, z, alpha, beta, gamma`.
pub const AXIS_COUNT: usize = 6;

/// Stable names of the pose axes, in pose order (positions in m, angles in rad).
pub const AXIS_NAMES: [&str; AXIS_COUNT] = ["x", "y", "z", "alpha", "beta", "gamma"];

/// Stable names of the metrics, in the order of [`AxisMetrics::to_array`].
pub const METRIC_NAMES: [&str; 6] = ["itae", "nitae", "rms", "max_abs", "steady_state", "lag_s"];

/// The metrics of one axis. Units: `u` is m for `x, y, z` and rad for the angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisMetrics {
    /// ITAE `∫ t |e| dt`, u·s².
    pub itae: f64,
    /// Normalised ITAE `∫ (t/T) |e| d(t/T)`, u.
    pub nitae: f64,
    /// RMS error `√((1/T) ∫ e² dt)`, u.
    pub rms: f64,
    /// Largest `|e|`, u.
    pub max_abs: f64,
    /// Largest `|e|` over the final window, u.
    pub steady_state: f64,
    /// Delay of the response behind the setpoint (cross-correlation peak), s; negative when the
    /// response leads.
    pub lag_s: f64,
}

impl AxisMetrics {
    /// Every metric undefined (NaN).
    pub const UNDEFINED: AxisMetrics = AxisMetrics {
        itae: f64::NAN,
        nitae: f64::NAN,
        rms: f64::NAN,
        max_abs: f64::NAN,
        steady_state: f64::NAN,
        lag_s: f64::NAN,
    };

    /// The metrics in the order of [`METRIC_NAMES`].
    pub fn to_array(&self) -> [f64; 6] {
        [self.itae, self.nitae, self.rms, self.max_abs, self.steady_state, self.lag_s]
    }
}

/// The metrics of the six axes, in pose order (see [`AXIS_NAMES`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseMetrics {
    /// One entry per axis `x, y, z` (m) and `alpha, beta, gamma` (rad).
    pub axes: [AxisMetrics; AXIS_COUNT],
}

impl PoseMetrics {
    /// Every metric of every axis undefined (NaN).
    pub const UNDEFINED: PoseMetrics = PoseMetrics { axes: [AxisMetrics::UNDEFINED; AXIS_COUNT] };

    /// Row `i` is axis `i` ([`AXIS_NAMES`]), column `j` metric `j` ([`METRIC_NAMES`]).
    pub fn to_rows(&self) -> [[f64; 6]; AXIS_COUNT] {
        self.axes.map(|axis| axis.to_array())
    }

    /// The metrics of the axis named `name` (one of [`AXIS_NAMES`]).
    pub fn axis(&self, name: &str) -> Option<&AxisMetrics> {
        AXIS_NAMES.iter().position(|n| *n == name).map(|i| &self.axes[i])
    }
}
