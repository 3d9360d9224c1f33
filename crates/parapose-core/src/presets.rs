//! Built-in robot descriptions for Rust users, tests and benchmarks.
//!
//! The Python package ships the same robots as TOML files (`python/parapose/robots/`); a test
//! checks that both give the same model to the last digit.

use crate::model::{LegSpec, RobotSpec, LEG_COUNT};
use crate::model_ups::{UpsLegSpec, UpsSpec};

/// `(B_i x, B_i y, a_i x, a_i y)` in mm and `theta0_i` in deg of the `thesis` preset (docs/design.md §3).
const THESIS_LEGS_MM_DEG: [[f64; 5]; LEG_COUNT] = [
    [147.126094542, 29.221777918, 131.467563772, 176.941500000, 21.075658897],
    [-48.256245251, 142.025824392, 87.502052098, 202.325000000, 98.924341103],
    [-98.869849292, 112.804046475, -218.969615870, 25.383500000, 141.075658897],
    [-98.869849292, -112.804046475, -218.969615870, -25.383500000, -141.075658897],
    [-48.256245251, -142.025824392, 87.502052098, -202.325000000, -98.924341103],
    [147.126094542, -29.221777918, 131.467563772, -176.941500000, -21.075658897],
];

/// Coupler length `L_AT` of the `thesis` preset, mm.
const THESIS_L_AT_MM: f64 = 163.7236;
/// Crank length `L_BT` of the `thesis` preset, mm.
const THESIS_L_BT_MM: f64 = 38.509;
/// Crank plane offset `L_z` of the `thesis` preset, mm.
const THESIS_L_Z_MM: f64 = 39.62;
/// Home height of the `thesis` preset, mm.
const THESIS_HOME_Z_MM: f64 = 118.5;
/// Default joint limit magnitude, deg.
const THESIS_LIMIT_DEG: f64 = 90.0;

/// The `thesis` robot of docs/design.md §3: vertical crank axes, base joints at radius 150 mm, home
/// `(0, 0, 118.5 mm, 0, 0, 0)`, joint limits ±90°, IK branch picked at home.
pub fn thesis_spec() -> RobotSpec {
    // Divide (not multiply by 1e-3) so that e.g. 118.5 mm is 0.1185 m correctly rounded.
    let mm = |value_mm: f64| value_mm / 1000.0;
    let limit_rad = THESIS_LIMIT_DEG.to_radians();
    let legs = THESIS_LEGS_MM_DEG.map(|[bx, by, ax, ay, theta0_deg]| LegSpec {
        base_joint_m: [mm(bx), mm(by), 0.0],
        crank_axis: [0.0, 0.0, 1.0],
        crank_reference: [1.0, 0.0, 0.0],
        theta0_rad: theta0_deg.to_radians(),
        l_z_m: mm(THESIS_L_Z_MM),
        l_bt_m: mm(THESIS_L_BT_MM),
        l_at_m: mm(THESIS_L_AT_MM),
        platform_joint_m: [mm(ax), mm(ay), 0.0],
        joint_limits_rad: [-limit_rad, limit_rad],
        ik_branch: None,
    });
    RobotSpec { legs, home: [0.0, 0.0, mm(THESIS_HOME_Z_MM), 0.0, 0.0, 0.0], tool: None }
}

/// `(B_i x, B_i y, a_i x, a_i y)` in mm of the `linuxcnc-hexapod` preset (docs/design.md §3b):
/// LinuxCNC's default genhexkins geometry in inches × 25.4.
const LINUXCNC_HEXAPOD_LEGS_MM: [[f64; 4]; LEG_COUNT] = [
    [-582.93, 336.55, -25.4, 292.1],
    [582.93, 336.55, 25.4, 292.1],
    [582.93, 336.55, 265.6586, -124.0536],
    [0.0, -673.1, 240.2586, -168.0464],
    [0.0, -673.1, -240.2586, -168.0464],
    [-582.93, 336.55, -265.6586, -124.0536],
];
/// Home height of the `linuxcnc-hexapod` preset (LinuxCNC's HOME z = 20 in), mm.
const LINUXCNC_HEXAPOD_HOME_Z_MM: f64 = 508.0;
/// Stroke of every strut of the `linuxcnc-hexapod` preset (home ± 150 mm), mm.
const LINUXCNC_HEXAPOD_STROKE_MM: [f64; 2] = [605.56, 905.56];
/// Cone limit of every passive joint of the `linuxcnc-hexapod` preset, deg.
const LINUXCNC_HEXAPOD_CONE_DEG: f64 = 30.0;

/// The `linuxcnc-hexapod` 6-UPS robot of docs/design.md §3b: a 3-6 platform (legs (6, 1), (2, 3)
/// and (4, 5) share a base joint), joints at z = 0, home `(0, 0, 508 mm, 0, 0, 0)`, stroke
/// [605.56, 905.56] mm, cone limits 30° about the strut directions at home, no strut offsets.
pub fn linuxcnc_hexapod_spec() -> UpsSpec {
    let mm = |value_mm: f64| value_mm / 1000.0;
    let cone_rad = LINUXCNC_HEXAPOD_CONE_DEG.to_radians();
    let legs = LINUXCNC_HEXAPOD_LEGS_MM.map(|[bx, by, ax, ay]| UpsLegSpec {
        base_joint_m: [mm(bx), mm(by), 0.0],
        platform_joint_m: [mm(ax), mm(ay), 0.0],
        strut_offset_m: 0.0,
        stroke_m: LINUXCNC_HEXAPOD_STROKE_MM.map(mm),
        base_cone_limit_rad: cone_rad,
        platform_cone_limit_rad: cone_rad,
        base_neutral_axis: None,
        platform_neutral_axis: None,
    });
    UpsSpec { legs, home: [0.0, 0.0, mm(LINUXCNC_HEXAPOD_HOME_Z_MM), 0.0, 0.0, 0.0], tool: None }
}
