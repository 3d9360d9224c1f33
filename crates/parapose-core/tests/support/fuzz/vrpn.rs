//! The VRPN stream's target: a cookie and a TCP stream of messages as a VRPN server sends them
//! (sender and type descriptions, `"vrpn_Tracker Pos_Quat"` poses, other types, a disconnect),
//! with edge values (lengths, microseconds, non-finite values, name lengths), then up to four
//! mutations (byte-level, a header's length field set to an edge value). The decoders (the
//! cookie check, [`split_message`], [`VrpnNames::describe`], [`check_time`], [`decode_pos_quat`])
//! must give the answer of [`expected_message`], written from the format's rules
//! (`docs/trackers-vrpn.md`), and an accepted pose must hold finite values and round-trip.

use arbitrary::{Result, Unstructured};
use parapose_core::protocol::{
    check_cookie, check_time, decode_pos_quat, encode_cookie, encode_pos_quat, split_message, VrpnError,
    VrpnHeader, VrpnNames, VrpnPosQuat, VRPN_COOKIE_LEN, VRPN_MAX_BODY_LEN, VRPN_MAX_NAME_LEN,
    VRPN_SENDER_DESCRIPTION, VRPN_TYPE_DESCRIPTION,
};

use super::mutate::{f64_value, mutate_bytes, MAX_INPUT_LEN};
use super::{counted, ensure, FuzzTarget, Tally, Violation};

/// The stream's type id of Pos_Quat (described in the stream, as a server does).
const POS_QUAT_ID: i32 = 3;

/// The VRPN target.
#[derive(Default)]
pub struct VrpnTarget {
    previous: Vec<u8>,
}

fn message(out: &mut Vec<u8>, length_field: u32, usec: u32, sender: i32, kind: i32, body: &[u8]) {
    for field in [length_field, 1_700_000_000, usec, sender as u32, kind as u32, 0] {
        out.extend_from_slice(&field.to_be_bytes());
    }
    out.extend_from_slice(body);
    out.resize(out.len() + (8 - body.len() % 8) % 8, 0);
}

fn description(u: &mut Unstructured<'_>, name: &[u8]) -> Result<Vec<u8>> {
    let mut body = Vec::new();
    let len_field = match u.int_in_range(0u8..=7)? {
        0 => u.arbitrary::<u32>()?,
        _ => name.len() as u32 + 1,
    };
    body.extend_from_slice(&len_field.to_be_bytes());
    body.extend_from_slice(name);
    body.push(0);
    Ok(body)
}

/// A stream: the cookie, then messages.
fn stream(u: &mut Unstructured<'_>) -> Result<Vec<u8>> {
    let mut out = encode_cookie().to_vec();
    if u.ratio(1u8, 16)? {
        out[11..13].copy_from_slice(&[u.arbitrary()?, u.arbitrary()?]);
    }
    let count = u.int_in_range(1usize..=12)?;
    for _ in 0..count {
        let usec = if u.ratio(1u8, 12)? {
            u.int_in_range(999_999u32..=u32::MAX)?
        } else {
            u.int_in_range(0..=999_999)?
        };
        match u.int_in_range(0u8..=9)? {
            0 => {
                let len = if u.ratio(1u8, 8)? { VRPN_MAX_NAME_LEN + 1 } else { u.int_in_range(0..=12)? };
                let name: Vec<u8> = (0..len).map(|i| b'a' + (i % 26) as u8).collect();
                let body = description(u, &name)?;
                message(
                    &mut out,
                    24 + body.len() as u32,
                    0,
                    u.int_in_range(0..=40)?,
                    VRPN_SENDER_DESCRIPTION,
                    &body,
                );
            }
            1 => {
                let body = description(u, b"vrpn_Tracker Pos_Quat")?;
                message(&mut out, 24 + body.len() as u32, 0, POS_QUAT_ID, VRPN_TYPE_DESCRIPTION, &body);
            }
            2 => {
                let body: Vec<u8> =
                    (0..u.int_in_range(0usize..=40)?).map(|_| u.arbitrary()).collect::<Result<_>>()?;
                message(&mut out, 24 + body.len() as u32, usec, 0, u.int_in_range(-6..=9)?, &body);
            }
            _ => {
                let value = VrpnPosQuat {
                    sensor: u.int_in_range(-1..=8)?,
                    position_m: [f64_value(u, 3.0)?, f64_value(u, 3.0)?, f64_value(u, 3.0)?],
                    quaternion_xyzw: [
                        f64_value(u, 1.0)?,
                        f64_value(u, 1.0)?,
                        f64_value(u, 1.0)?,
                        f64_value(u, 1.0)?,
                    ],
                };
                let mut body = encode_pos_quat(&value).to_vec();
                if u.ratio(1u8, 10)? {
                    body.truncate(u.int_in_range(0..=63)?);
                }
                message(&mut out, 24 + body.len() as u32, usec, u.int_in_range(0..=3)?, POS_QUAT_ID, &body);
            }
        }
    }
    Ok(out)
}

/// What one message of the stream must give, from the format's rules: `Ok(None)` when the bytes
/// left do not hold it, `Err` for a refusal; `Ok(Some(used))` when it is taken.
fn expected_frame(bytes: &[u8]) -> std::result::Result<Option<usize>, VrpnError> {
    if bytes.len() < 24 {
        return Ok(None);
    }
    let length = u32::from_be_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
    if length < 24 {
        return Err(VrpnError::BadLength { length });
    }
    let body = (length - 24) as usize;
    if body > VRPN_MAX_BODY_LEN {
        return Err(VrpnError::TooLong { length: length - 24 });
    }
    let total = 24 + body.div_ceil(8) * 8;
    Ok((bytes.len() >= total).then_some(total))
}

/// The refusal (or not) of a message's content, from the rules: descriptions need a length field
/// that counts a NUL-terminated name of at most the limit; a pose, a microsecond field under 10⁶,
/// 64 bytes and finite values.
fn expected_message(
    header: &VrpnHeader,
    body: &[u8],
    pos_quat: Option<i32>,
) -> std::result::Result<(), VrpnError> {
    if header.kind == VRPN_SENDER_DESCRIPTION || header.kind == VRPN_TYPE_DESCRIPTION {
        let ok = body.len() >= 4 && {
            let len = u32::from_be_bytes([body[0], body[1], body[2], body[3]]) as usize;
            len >= 1
                && body.len() >= 4 + len
                && body[3 + len] == 0
                && !body[4..3 + len].contains(&0)
                && len - 1 <= VRPN_MAX_NAME_LEN
        };
        return if ok { Ok(()) } else { Err(VrpnError::BadDescription) };
    }
    if header.kind < 0 || Some(header.kind) != pos_quat {
        return Ok(());
    }
    if header.time_usec >= 1_000_000 {
        return Err(VrpnError::BadTimestamp { usec: header.time_usec });
    }
    if body.len() != 64 {
        return Err(VrpnError::BadPosQuat { length: body.len() as u32 });
    }
    let finite = (0..7).all(|i| {
        let at = 8 + 8 * i;
        f64::from_be_bytes(body[at..at + 8].try_into().unwrap_or([0; 8])).is_finite()
    });
    if finite {
        Ok(())
    } else {
        Err(VrpnError::NonFinite)
    }
}

impl FuzzTarget for VrpnTarget {
    fn name(&self) -> &'static str {
        "vrpn_stream"
    }

    fn input_bytes(&self) -> usize {
        4096
    }

    fn run_one(&mut self, u: &mut Unstructured<'_>, tally: &mut Tally) -> std::result::Result<(), Violation> {
        let mut bytes = stream(u).unwrap_or_default();
        for _ in 0..u.int_in_range(0u8..=4).unwrap_or(0) {
            if u.ratio(1u8, 4).unwrap_or(false) && bytes.len() >= VRPN_COOKIE_LEN + 4 {
                let edge = *u.choose(&[0u32, 23, 24, 25, 31, 4120, 4121, u32::MAX]).unwrap_or(&0);
                bytes[VRPN_COOKIE_LEN..VRPN_COOKIE_LEN + 4].copy_from_slice(&edge.to_be_bytes());
            } else {
                let _ = mutate_bytes(u, &mut bytes, &self.previous);
            }
        }
        bytes.truncate(MAX_INPUT_LEN);
        tally.bytes += bytes.len() as u64;
        let Some(cookie) =
            bytes.get(..VRPN_COOKIE_LEN).and_then(|c| <[u8; VRPN_COOKIE_LEN]>::try_from(c).ok())
        else {
            self.previous = bytes;
            return Ok(());
        };
        let checked = counted(tally, || check_cookie(&cookie));
        let expected_cookie = if &cookie[..11] != b"vrpn: ver. " {
            Err(VrpnError::NotVrpn)
        } else if &cookie[11..13] != b"07" {
            let major = match (cookie[11], cookie[12]) {
                (a @ b'0'..=b'9', b @ b'0'..=b'9') => (a - b'0') * 10 + (b - b'0'),
                _ => u8::MAX,
            };
            Err(VrpnError::WrongVersion { major })
        } else {
            Ok(())
        };
        ensure(checked.map(|_| ()) == expected_cookie, || {
            format!("cookie {checked:?}, expected {expected_cookie:?}")
        })?;
        if let Err(error) = checked {
            tally.refuse_code(error.code());
        }
        let mut names = VrpnNames::default();
        let mut at = VRPN_COOKIE_LEN;
        loop {
            let rest = &bytes[at..];
            let framed = counted(tally, || split_message(rest));
            let expected = expected_frame(rest);
            ensure(framed.map(|m| m.map(|(_, _, used)| used)) == expected, || {
                format!("split at {at}: {framed:?}, expected {expected:?}")
            })?;
            let (header, body, used) = match framed {
                Ok(Some(m)) => m,
                Ok(None) => break,
                Err(error) => {
                    tally.refuse_code(error.code());
                    break;
                }
            };
            let expected = expected_message(&header, body, names.pos_quat_type);
            let outcome = counted(tally, || {
                if header.kind < 0 {
                    return names.describe(&header, body);
                }
                if Some(header.kind) != names.pos_quat_type {
                    return Ok(());
                }
                check_time(&header)?;
                let value = decode_pos_quat(body)?;
                let finite = value.position_m.iter().chain(&value.quaternion_xyzw).all(|v| v.is_finite());
                let mut again = encode_pos_quat(&value);
                again[4..8].copy_from_slice(&body[4..8]);
                // A check failure is reported through a code the oracle never gives.
                if !finite || again[..] != body[..] {
                    return Err(VrpnError::BufferTooSmall);
                }
                Ok(())
            });
            ensure(outcome == expected, || {
                format!("message at {at} ({header:?}): {outcome:?}, expected {expected:?}")
            })?;
            match outcome {
                Ok(()) => tally.accepted += 1,
                Err(error) => tally.refuse_code(error.code()),
            }
            at += used;
        }
        self.previous = bytes;
        Ok(())
    }
}
