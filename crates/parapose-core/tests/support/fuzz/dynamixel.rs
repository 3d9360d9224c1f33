//! The Dynamixel Protocol 2.0 stream decoder's target ([`DynamixelStreamTarget`]).
//!
//! An input is a stream of up to six valid packets (random ids and instructions, parameters biased
//! towards the header `FF FF FD` so that stuffing is exercised, some of them status packets), with
//! garbage between them, then up to three byte-level mutations. Fed to a [`PacketDecoder`] in
//! random chunk sizes: without a mutation, the packets decoded must be exactly those encoded (the
//! oracle: the encoder); with one, every packet accepted must re-encode to bytes found in the input
//! (nothing is made up), and its status view must answer without panicking. Refusals are counted by
//! their code ([`DYNAMIXEL_ERROR_CODES`](parapose_core::protocol::dynamixel::DYNAMIXEL_ERROR_CODES)).

use arbitrary::{Result, Unstructured};
use parapose_core::protocol::dynamixel::{Packet, PacketDecoder, PacketWriter, DXL_MAX_PACKET_LEN};

use super::mutate::{garbage, mutate_bytes};
use super::{counted, ensure, FuzzTarget, Tally, Violation};

/// Bytes that make headers, stuffing and lengths likely.
const ALPHABET: [u8; 6] = [0xFF, 0xFD, 0x00, 0x55, 0x01, 0x02];
/// Packets decoded from one input at most (2048 bytes of 10-byte packets), preallocated.
const MAX_PACKETS: usize = 256;

/// The decoder of `dynamixel.rs` on fuzzed streams.
#[derive(Default)]
pub struct DynamixelStreamTarget {
    decoded: Vec<core::result::Result<Packet, parapose_core::protocol::dynamixel::DynamixelError>>,
}

/// One packet to encode: id, instruction, parameters.
type Spec = (u8, u8, Vec<u8>);
/// One input: the packets encoded, the stream, whether it is intact, the chunk sizes it is fed in.
type Input = (Vec<Spec>, Vec<u8>, bool, Vec<usize>);

fn spec(u: &mut Unstructured<'_>) -> Result<Spec> {
    let id = if u.ratio(1u8, 8)? { 0xFE } else { u.int_in_range(0u8..=0xFC)? };
    let instruction = *u.choose(&[0x01, 0x02, 0x03, 0x55, 0x55, 0x82, 0x83, 0x8A])?;
    let len = u.int_in_range(0usize..=40)?;
    let mut params = Vec::with_capacity(len);
    for _ in 0..len {
        params.push(if u.ratio(1u8, 2)? { *u.choose(&ALPHABET)? } else { u.arbitrary()? });
    }
    Ok((id, instruction, params))
}

fn encode((id, instruction, params): &Spec, out: &mut Vec<u8>) {
    let mut buffer = [0u8; DXL_MAX_PACKET_LEN];
    let mut writer = PacketWriter::new(&mut buffer, *id, *instruction);
    writer.push(params);
    let n = writer.finish().expect("a packet within the codec's limits");
    out.extend_from_slice(&buffer[..n]);
}

impl FuzzTarget for DynamixelStreamTarget {
    fn name(&self) -> &'static str {
        "dynamixel_stream"
    }

    fn input_bytes(&self) -> usize {
        4096
    }

    fn run_one(
        &mut self,
        u: &mut Unstructured<'_>,
        tally: &mut Tally,
    ) -> core::result::Result<(), Violation> {
        let built = (|| -> Result<Input> {
            let mut specs = Vec::new();
            let mut stream = Vec::new();
            for _ in 0..u.int_in_range(0usize..=6)? {
                if u.ratio(1u8, 3)? {
                    // Garbage without a header: the packets after it are still found.
                    let mut noise = Vec::new();
                    garbage(u, &ALPHABET, 12, &mut noise)?;
                    stream.extend(noise.into_iter().filter(|&b| b != 0xFD));
                }
                let spec = spec(u)?;
                encode(&spec, &mut stream);
                specs.push(spec);
            }
            let mutations = if u.ratio(1u8, 2)? { 0 } else { u.int_in_range(1usize..=3)? };
            let other = stream.clone();
            for _ in 0..mutations {
                mutate_bytes(u, &mut stream, &other)?;
            }
            let unstuffed = u.ratio(1u8, 4)?;
            if unstuffed {
                // A packet whose body holds an unstuffed header, under a valid CRC (what
                // dynamixel-sdk 4.1.0 sends for such a body): its stuffing is refused.
                let next: u8 = u.arbitrary()?;
                let body = [0x55, 0x00, 0xFF, 0xFF, 0xFD, if next == 0xFD { 0x00 } else { next }];
                let start = stream.len();
                stream.extend_from_slice(&[0xFF, 0xFF, 0xFD, 0x00, 1, body.len() as u8 + 2, 0]);
                stream.extend_from_slice(&body);
                let crc = parapose_core::protocol::dynamixel::dxl_crc16(0, &stream[start..]);
                stream.extend_from_slice(&crc.to_le_bytes());
            }
            let mut chunks = Vec::new();
            while chunks.iter().sum::<usize>() < stream.len() {
                chunks.push(u.int_in_range(1usize..=64)?);
            }
            Ok((specs, stream, mutations == 0 && !unstuffed, chunks))
        })();
        let Ok((specs, stream, intact, chunks)) = built else { return Ok(()) };
        tally.bytes += stream.len() as u64;
        self.decoded.clear();
        self.decoded.reserve(MAX_PACKETS);
        let decoded = &mut self.decoded;
        counted(tally, || {
            let mut decoder = PacketDecoder::default();
            let mut at = 0;
            for chunk in &chunks {
                let mut rest = &stream[at..(at + chunk).min(stream.len())];
                at += chunk;
                while !rest.is_empty() {
                    let n = decoder.feed(rest);
                    rest = &rest[n..];
                    while let Some(event) = decoder.next_packet() {
                        if decoded.len() < MAX_PACKETS {
                            decoded.push(event);
                        }
                        if let Ok(packet) = &event {
                            if let Ok(status) = packet.status() {
                                let _ = (status.alert(), status.fault(), status.answer(status.id, 4));
                            }
                        }
                    }
                }
            }
        });
        let mut accepted = Vec::new();
        for event in &self.decoded {
            match event {
                Ok(packet) => {
                    tally.accepted += 1;
                    accepted.push((packet.id, packet.instruction, packet.params().to_vec()));
                }
                Err(error) => tally.refuse_code(error.code()),
            }
        }
        if intact {
            return ensure(accepted == specs, || format!("decoded {accepted:?}, encoded {specs:?}"));
        }
        for spec in &accepted {
            let mut bytes = Vec::new();
            encode(spec, &mut bytes);
            let found = stream.windows(bytes.len()).any(|window| window == bytes.as_slice());
            ensure(found, || format!("accepted {spec:?}, whose bytes {bytes:02x?} are not in the input"))?;
        }
        Ok(())
    }
}
