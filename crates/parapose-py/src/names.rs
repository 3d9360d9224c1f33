//! The kinematic status names of the core enums, exported so that Python reads them instead of
//! copying them: `LEG_STATUS_NAMES` (`ik` per-leg codes), `FK_STATUS_NAMES` (`fk` solver codes)
//! and `SINGULARITY_NAMES` (`singularity` kinds). Index = the numeric code the bindings return.

use parapose_core::kinematics::{FkStatus, LegStatus, SingularityKind};
use pyo3::prelude::*;

// The index of a name is its code: each `ALL` lists its enum in numeric order.
const _: () = {
    let mut i = 0;
    while i < LegStatus::ALL.len() {
        assert!(LegStatus::ALL[i] as usize == i);
        i += 1;
    }
    let mut i = 0;
    while i < FkStatus::ALL.len() {
        assert!(FkStatus::ALL[i] as usize == i);
        i += 1;
    }
    let mut i = 0;
    while i < SingularityKind::ALL.len() {
        assert!(SingularityKind::ALL[i] as usize == i);
        i += 1;
    }
};

/// Register the name lists on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LEG_STATUS_NAMES", LegStatus::ALL.map(LegStatus::name).to_vec())?;
    m.add("FK_STATUS_NAMES", FkStatus::ALL.map(FkStatus::name).to_vec())?;
    m.add("SINGULARITY_NAMES", SingularityKind::ALL.map(SingularityKind::name).to_vec())?;
    Ok(())
}
