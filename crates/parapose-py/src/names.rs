//! The kinematic status names of the core enums, exported so that Python reads them instead of
//! copying them: `LEG_STATUS_NAMES` (`ik` per-leg codes), `FK_STATUS_NAMES` (`fk` solver codes)
//! `UPS_LEG_STATUS_NAMES` (`UpsModel.ik` per-leg codes) and `SINGULARITY_NAMES` (`singularity` kinds). Index = the numeric code the bindings return.

use parapose_core::kinematics::ups::UpsLegStatus;
use parapose_core::kinematics::{FkStatus, LegStatus, SingularityKind};
use pyo3::prelude::*;
use strum::VariantArray;

// The index of a name is its code: each `VARIANTS` lists its enum in numeric order.
const _: () = {
    let mut i = 0;
    while i < LegStatus::VARIANTS.len() {
        assert!(LegStatus::VARIANTS[i] as usize == i);
        i += 1;
    }
    let mut i = 0;
    while i < FkStatus::VARIANTS.len() {
        assert!(FkStatus::VARIANTS[i] as usize == i);
        i += 1;
    }
    let mut i = 0;
    while i < UpsLegStatus::VARIANTS.len() {
        assert!(UpsLegStatus::VARIANTS[i] as usize == i);
        i += 1;
    }
    let mut i = 0;
    while i < SingularityKind::VARIANTS.len() {
        assert!(SingularityKind::VARIANTS[i] as usize == i);
        i += 1;
    }
};

/// Register the name lists on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LEG_STATUS_NAMES", LegStatus::VARIANTS.iter().map(|s| s.name()).collect::<Vec<_>>())?;
    m.add("UPS_LEG_STATUS_NAMES", UpsLegStatus::VARIANTS.iter().map(|s| s.name()).collect::<Vec<_>>())?;
    m.add("FK_STATUS_NAMES", FkStatus::VARIANTS.iter().map(|s| s.name()).collect::<Vec<_>>())?;
    m.add("SINGULARITY_NAMES", SingularityKind::VARIANTS.iter().map(|s| s.name()).collect::<Vec<_>>())?;
    Ok(())
}
