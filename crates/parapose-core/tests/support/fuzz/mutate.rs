//! Mutations shared by the targets: the byte-level ones (bit flip, byte replacement,
//! truncation, extension, splice) and the edge values a field is set to.

use arbitrary::{Result, Unstructured};

/// Bytes an input grows to at most (a mutation that would pass it does nothing).
pub const MAX_INPUT_LEN: usize = 2048;

/// Finite values at the edges: zeros of both signs, subnormals, the largest, and values at,
/// just inside and just outside the default plausibility bounds (5 m, π + 10⁻⁶ rad).
pub const FINITE_EDGES: [f64; 16] = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    f64::MIN_POSITIVE,
    f64::MAX,
    f64::MIN,
    1e300,
    5.0,
    -5.0,
    5.000_000_000_000_001,
    -5.000_000_000_000_001,
    std::f64::consts::PI + 1e-6,
    -(std::f64::consts::PI + 1e-6),
    std::f64::consts::PI + 1.000_001e-6,
    1e-3,
];

/// Bit patterns that are not finite: quiet and signalling NaNs of both signs, with payloads,
/// and the infinities.
pub const NON_FINITE_BITS: [u64; 7] = [
    0x7ff8_0000_0000_0000,
    0xfff8_0000_0000_0000,
    0x7ff0_0000_0000_0001,
    0x7fff_ffff_ffff_ffff,
    0xffff_ffff_ffff_ffff,
    0x7ff0_0000_0000_0000,
    0xfff0_0000_0000_0000,
];

/// A value for a field: mostly `plausible`, else an edge value, a NaN or infinity, or any bits.
pub fn f64_value(u: &mut Unstructured<'_>, plausible: f64) -> Result<f64> {
    Ok(match u.int_in_range(0u8..=9)? {
        0 => *u.choose(&FINITE_EDGES)?,
        1 => f64::from_bits(*u.choose(&NON_FINITE_BITS)?),
        2 => f64::from_bits(u.arbitrary()?),
        _ => plausible * (u.int_in_range(0u32..=2_000_000)? as f64 / 1e6 - 1.0),
    })
}

/// Flips one bit, replaces one byte, truncates, extends, or splices `other` in, once.
pub fn mutate_bytes(u: &mut Unstructured<'_>, bytes: &mut Vec<u8>, other: &[u8]) -> Result<()> {
    let len = bytes.len();
    match u.int_in_range(0u8..=4)? {
        0 if len > 0 => {
            let at = u.choose_index(len)?;
            bytes[at] ^= 1 << u.int_in_range(0u8..=7)?;
        }
        1 if len > 0 => {
            let at = u.choose_index(len)?;
            bytes[at] = u.arbitrary()?;
        }
        2 => bytes.truncate(u.int_in_range(0..=len)?),
        3 => {
            let extra = u.int_in_range(1usize..=16)?.min(MAX_INPUT_LEN.saturating_sub(len));
            for _ in 0..extra {
                bytes.push(u.arbitrary()?);
            }
        }
        4 => {
            // The head of this input up to one cut, then `other` from another cut.
            let keep = u.int_in_range(0..=len)?;
            let from = u.int_in_range(0..=other.len())?;
            bytes.truncate(keep);
            let room = MAX_INPUT_LEN.saturating_sub(keep);
            bytes.extend(other[from..].iter().take(room));
        }
        _ => {}
    }
    Ok(())
}

/// Appends up to `max_len` bytes of garbage: uniform, or drawn from `alphabet`.
pub fn garbage(u: &mut Unstructured<'_>, alphabet: &[u8], max_len: usize, out: &mut Vec<u8>) -> Result<()> {
    let len = u.int_in_range(0..=max_len)?.min(MAX_INPUT_LEN.saturating_sub(out.len()));
    let uniform = u.ratio(1u8, 2)?;
    for _ in 0..len {
        out.push(if uniform { u.arbitrary()? } else { *u.choose(alphabet)? });
    }
    Ok(())
}
