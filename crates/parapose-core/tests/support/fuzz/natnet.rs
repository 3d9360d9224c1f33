//! The NatNet target: an input is one of the emulator's packets (`tests/data/natnet/`: server
//! info, model definitions and frames of NatNet 3.0, 3.1, 4.0 and 4.1), then up to four
//! mutations: byte-level ones, a 4-byte field set to an edge count or size (−1, 0, 1, huge), and
//! half of the time the header's size set to the length, so that the checks behind it are
//! reached. It is decoded as its message id says, with a version drawn independently (a stream
//! misread as another version must be refused, never panic), and the requests are encoded into a
//! buffer of a drawn length. An unmutated packet decoded with its own version must be accepted; an
//! accepted frame holds at most `MOCAP_MAX_BODIES` bodies, the rest counted.

use arbitrary::{Result, Unstructured};
use parapose_core::protocol::{
    decode_model_definitions, encode_request, natnet_message, MocapFrame, NatNetError, NatNetFrameDecoder,
    NatNetVersion, ServerInfo, UpAxis, MOCAP_MAX_BODIES, NATNET_REQUEST_MAX_LEN,
};

use super::mutate::mutate_bytes;
use super::{counted, ensure, FuzzTarget, Tally, Violation};

macro_rules! packets {
    ($($kind:literal),*) => {
        [$(
            (30u8, include_bytes!(concat!("../../data/natnet/", $kind, "_30.bin")) as &[u8]),
            (31u8, include_bytes!(concat!("../../data/natnet/", $kind, "_31.bin")) as &[u8]),
            (40u8, include_bytes!(concat!("../../data/natnet/", $kind, "_40.bin")) as &[u8]),
            (41u8, include_bytes!(concat!("../../data/natnet/", $kind, "_41.bin")) as &[u8]),
        )*]
    };
}

/// The seeds, with their version (`major * 10 + minor`).
const PACKETS: [(u8, &[u8]); 16] = packets!("serverinfo", "modeldef", "frame", "frame_untracked");

/// The versions an input is decoded with: the four served, and ones refused.
const VERSIONS: [u8; 7] = [30, 31, 40, 41, 42, 29, 50];

const EDGE_FIELDS: [i32; 6] = [-1, 0, 1, 1000, i32::MAX, i32::MIN];

fn version(tag: u8) -> NatNetVersion {
    NatNetVersion { major: tag / 10, minor: tag % 10, build: 0, revision: 0 }
}

/// The NatNet decoders under fuzzing.
#[derive(Debug, Default)]
pub struct NatNetTarget {
    bytes: Vec<u8>,
    frame: MocapFrame,
}

impl NatNetTarget {
    fn decode(&mut self, tag: u8, tally: &mut Tally) -> std::result::Result<(), NatNetError> {
        let bytes = &self.bytes;
        let id = bytes.get(..2).map(|b| u16::from_le_bytes([b[0], b[1]]));
        let frame = &mut self.frame;
        counted(tally, || match id {
            Some(natnet_message::SERVERINFO) => ServerInfo::decode(bytes).map(|_| ()),
            Some(natnet_message::MODELDEF) => {
                decode_model_definitions(bytes, version(tag), |_| {}).map(|_| ())
            }
            _ => NatNetFrameDecoder::new(version(tag), UpAxis::Y, Some(10_000_000))?
                .decode(bytes, frame)
                .map(|_| ()),
        })
    }
}

impl FuzzTarget for NatNetTarget {
    fn name(&self) -> &'static str {
        "natnet"
    }

    fn input_bytes(&self) -> usize {
        256
    }

    fn run_one(&mut self, u: &mut Unstructured<'_>, tally: &mut Tally) -> std::result::Result<(), Violation> {
        let Ok(plan) = plan(u) else { return Ok(()) };
        let (seed, tag, mutated, request) = plan;
        self.bytes.clear();
        self.bytes.extend_from_slice(PACKETS[seed].1);
        for mutation in &mutated {
            apply(*mutation, &mut self.bytes);
        }
        tally.bytes += self.bytes.len() as u64;
        let result = self.decode(tag, tally);
        match result {
            Ok(()) => {
                tally.accepted += 1;
                let stored = self.frame.bodies().len();
                ensure(stored <= MOCAP_MAX_BODIES, || format!("{stored} bodies stored"))?;
            }
            Err(error) => {
                tally.refuse_code(error.code());
                ensure(!mutated.is_empty() || tag != PACKETS[seed].0, || {
                    format!("packet {seed} of its own version {tag} refused: {error}")
                })?;
            }
        }
        let (id, len) = request;
        let mut out = [0u8; NATNET_REQUEST_MAX_LEN];
        let encoded = counted(tally, || encode_request(id, NatNetVersion::NEWEST, &mut out[..len]));
        match encoded {
            Ok(n) => ensure(n <= len, || format!("request of {n} bytes in {len}"))?,
            Err(error) => tally.refuse_code(error.code()),
        }
        Ok(())
    }
}

/// One mutation, drawn before it is applied (so the input's bytes are not borrowed meanwhile).
#[derive(Clone, Copy, Debug)]
enum Mutation {
    /// A byte-level mutation, by the seed of its own draw.
    Bytes(u64),
    /// The 4 bytes at (offset mod length) set to a value.
    Field(usize, i32),
    /// The header's size set to the length.
    Resize,
}

type Plan = (usize, u8, Vec<Mutation>, (u16, usize));

fn plan(u: &mut Unstructured<'_>) -> Result<Plan> {
    let seed = u.choose_index(PACKETS.len())?;
    let tag = if u.ratio(1u8, 2)? { PACKETS[seed].0 } else { *u.choose(&VERSIONS)? };
    let mut mutations = Vec::new();
    for _ in 0..u.int_in_range(0u8..=4)? {
        mutations.push(match u.int_in_range(0u8..=2)? {
            0 => Mutation::Bytes(u.arbitrary()?),
            1 => Mutation::Field(u.arbitrary()?, *u.choose(&EDGE_FIELDS)?),
            _ => Mutation::Resize,
        });
    }
    if u.ratio(1u8, 2)? {
        mutations.push(Mutation::Resize);
    }
    let id =
        *u.choose(&[natnet_message::CONNECT, natnet_message::REQUEST_MODELDEF, natnet_message::KEEPALIVE])?;
    Ok((seed, tag, mutations, (id, u.int_in_range(0..=NATNET_REQUEST_MAX_LEN)?)))
}

fn apply(mutation: Mutation, bytes: &mut Vec<u8>) {
    match mutation {
        Mutation::Bytes(seed) => {
            let draw = seed.to_le_bytes();
            let other = PACKETS[(seed % PACKETS.len() as u64) as usize].1;
            let _ = mutate_bytes(&mut Unstructured::new(&draw), bytes, other);
        }
        Mutation::Field(offset, value) if bytes.len() >= 4 => {
            let at = offset % (bytes.len() - 3);
            bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
        }
        Mutation::Resize if bytes.len() >= 4 => {
            let size = u16::try_from(bytes.len() - 4).unwrap_or(u16::MAX);
            bytes[2..4].copy_from_slice(&size.to_le_bytes());
        }
        _ => {}
    }
}
