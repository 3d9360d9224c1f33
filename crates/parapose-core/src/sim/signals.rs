//! Recorded signals of a run: caller-provided buffers ([`SignalsMut`]) or owned ones ([`Signals`]).

use crate::model::LEG_COUNT;
use crate::sim_error::SimError;

/// Borrowed buffers to record a run into, one row per trajectory sample (`N + 1` rows each).
/// Row `k` is written when sample `k` completes; rows from
/// [`RunSummary::samples_run`](super::RunSummary::samples_run) on are left as they were.
#[derive(Debug)]
pub struct SignalsMut<'a> {
    /// `t_k = k · dt`, s.
    pub time_s: &'a mut [f64],
    /// The setpoint pose, m and rad.
    pub pose_setpoint: &'a mut [[f64; 6]],
    /// The plant's true pose (disturbance included), m and rad.
    pub pose_true: &'a mut [[f64; 6]],
    /// The pose estimate the controller used (tracker or ideal, measurement noise included).
    pub pose_estimate: &'a mut [[f64; 6]],
    /// The joint setpoints `θ_ff + C` sent to the servos, rad.
    pub joint_setpoints_rad: &'a mut [[f64; LEG_COUNT]],
    /// The true actuator angles, rad.
    pub joint_angles_rad: &'a mut [[f64; LEG_COUNT]],
    /// The actuators' potentiometer readings (what the servos see), rad.
    pub joint_measured_rad: &'a mut [[f64; LEG_COUNT]],
    /// The servo voltages applied from `t_k` to `t_{k+1}` (at the last sample: those of the
    /// last step, held), V.
    pub voltages_v: &'a mut [[f64; LEG_COUNT]],
}

impl SignalsMut<'_> {
    /// `Ok(())` when every buffer has `samples` rows.
    pub fn check_length(&self, samples: usize) -> Result<(), SimError> {
        let lengths = [
            ("time_s", self.time_s.len()),
            ("pose_setpoint", self.pose_setpoint.len()),
            ("pose_true", self.pose_true.len()),
            ("pose_estimate", self.pose_estimate.len()),
            ("joint_setpoints_rad", self.joint_setpoints_rad.len()),
            ("joint_angles_rad", self.joint_angles_rad.len()),
            ("joint_measured_rad", self.joint_measured_rad.len()),
            ("voltages_v", self.voltages_v.len()),
        ];
        for (buffer, found) in lengths {
            if found != samples {
                return Err(SimError::BufferLength { buffer, expected: samples, found });
            }
        }
        Ok(())
    }

    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn write(
        &mut self,
        k: usize,
        time_s: f64,
        setpoint: &[f64; 6],
        pose_true: &[f64; 6],
        estimate: &[f64; 6],
        joint_setpoints: &[f64; LEG_COUNT],
        joint_angles: &[f64; LEG_COUNT],
        joint_measured: &[f64; LEG_COUNT],
        voltages: &[f64; LEG_COUNT],
    ) {
        self.time_s[k] = time_s;
        self.pose_setpoint[k] = *setpoint;
        self.pose_true[k] = *pose_true;
        self.pose_estimate[k] = *estimate;
        self.joint_setpoints_rad[k] = *joint_setpoints;
        self.joint_angles_rad[k] = *joint_angles;
        self.joint_measured_rad[k] = *joint_measured;
        self.voltages_v[k] = *voltages;
    }
}

/// Owned recorded signals (fields as in [`SignalsMut`]); after a run, truncated to the samples
/// run, so every row is a real sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Signals {
    /// s.
    pub time_s: Vec<f64>,
    /// m, rad.
    pub pose_setpoint: Vec<[f64; 6]>,
    /// m, rad.
    pub pose_true: Vec<[f64; 6]>,
    /// m, rad.
    pub pose_estimate: Vec<[f64; 6]>,
    /// rad.
    pub joint_setpoints_rad: Vec<[f64; LEG_COUNT]>,
    /// rad.
    pub joint_angles_rad: Vec<[f64; LEG_COUNT]>,
    /// rad.
    pub joint_measured_rad: Vec<[f64; LEG_COUNT]>,
    /// V.
    pub voltages_v: Vec<[f64; LEG_COUNT]>,
}

impl Signals {
    /// Zero-filled buffers of `samples` rows.
    pub fn zeros(samples: usize) -> Self {
        Self {
            time_s: vec![0.0; samples],
            pose_setpoint: vec![[0.0; 6]; samples],
            pose_true: vec![[0.0; 6]; samples],
            pose_estimate: vec![[0.0; 6]; samples],
            joint_setpoints_rad: vec![[0.0; LEG_COUNT]; samples],
            joint_angles_rad: vec![[0.0; LEG_COUNT]; samples],
            joint_measured_rad: vec![[0.0; LEG_COUNT]; samples],
            voltages_v: vec![[0.0; LEG_COUNT]; samples],
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The buffers, borrowed for a run.
    pub fn view_mut(&mut self) -> SignalsMut<'_> {
        SignalsMut {
            time_s: &mut self.time_s,
            pose_setpoint: &mut self.pose_setpoint,
            pose_true: &mut self.pose_true,
            pose_estimate: &mut self.pose_estimate,
            joint_setpoints_rad: &mut self.joint_setpoints_rad,
            joint_angles_rad: &mut self.joint_angles_rad,
            joint_measured_rad: &mut self.joint_measured_rad,
            voltages_v: &mut self.voltages_v,
        }
    }

    /// Keep the first `samples` rows.
    pub fn truncate(&mut self, samples: usize) {
        self.time_s.truncate(samples);
        self.pose_setpoint.truncate(samples);
        self.pose_true.truncate(samples);
        self.pose_estimate.truncate(samples);
        self.joint_setpoints_rad.truncate(samples);
        self.joint_angles_rad.truncate(samples);
        self.joint_measured_rad.truncate(samples);
        self.voltages_v.truncate(samples);
    }
}
