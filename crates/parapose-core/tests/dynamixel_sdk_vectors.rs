//! Parapose's Dynamixel Protocol 2.0 codec against ROBOTIS's `dynamixel-sdk`: every packet in
//! `tests/data/dynamixel-sdk-vectors.txt` (written by `tests/dynamixel_sdk_vectors.py` from what
//! the SDK sends; `tests/test_dynamixel_sdk.py` checks the file is still what the SDK sends) is
//! encoded by Parapose to the same bytes, and the status packets the SDK builds decode to the
//! error byte and data they were built from — stuffing cases included.

use parapose_core::protocol::dynamixel::{
    encode_ping, encode_read, encode_status, encode_sync_read, encode_sync_write, encode_write, PacketDecoder,
};

fn hex(text: &str) -> Vec<u8> {
    if text == "-" {
        return Vec::new();
    }
    (0..text.len()).step_by(2).map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap()).collect()
}

fn num<T: std::str::FromStr>(text: &str) -> T
where
    T::Err: std::fmt::Debug,
{
    text.parse().unwrap()
}

fn vectors() -> Vec<(Vec<String>, Vec<u8>)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/dynamixel-sdk-vectors.txt");
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|line| !line.starts_with('#') && !line.trim().is_empty())
        .map(|line| {
            let (request, bytes) = line.split_once(" = ").unwrap();
            (request.split(' ').map(str::to_string).collect(), hex(bytes))
        })
        .collect()
}

#[test]
fn parapose_encodes_what_the_sdk_sends() {
    let mut checked = 0;
    for (request, expected) in vectors() {
        let mut out = [0u8; 256];
        let a: Vec<&str> = request.iter().map(String::as_str).collect();
        let n = match a[0] {
            "ping" => encode_ping(num(a[1]), &mut out),
            "read" => encode_read(num(a[1]), num(a[2]), num(a[3]), &mut out),
            "write" => encode_write(num(a[1]), num(a[2]), &hex(a[3]), &mut out),
            "sync_write" => {
                let (ids, values): (Vec<u8>, Vec<i32>) = a[3]
                    .split(',')
                    .map(|item| {
                        let (id, value) = item.split_once(':').unwrap();
                        (num::<u8>(id), num::<i64>(value) as i32)
                    })
                    .unzip();
                encode_sync_write(num(a[1]), num(a[2]), &ids, &values, &mut out)
            }
            "sync_read" => {
                let ids: Vec<u8> = a[3].split(',').map(num).collect();
                encode_sync_read(num(a[1]), num(a[2]), &ids, &mut out)
            }
            "status" => encode_status(num(a[1]), num(a[2]), &hex(a[3]), &mut out),
            other => panic!("unknown vector kind {other}"),
        }
        .unwrap();
        assert_eq!(&out[..n], expected.as_slice(), "{request:?}");
        checked += 1;
    }
    assert!(checked >= 19, "only {checked} vectors");
}

#[test]
fn parapose_decodes_the_status_packets_the_sdk_builds() {
    let statuses: Vec<_> = vectors().into_iter().filter(|(r, _)| r[0] == "status").collect();
    assert!(statuses.len() >= 5);
    // All in one stream, split at an awkward size, as a serial port delivers them.
    let stream: Vec<u8> = statuses.iter().flat_map(|(_, bytes)| bytes.clone()).collect();
    let mut decoder = PacketDecoder::default();
    let mut decoded = Vec::new();
    for chunk in stream.chunks(5) {
        let mut rest = chunk;
        while !rest.is_empty() {
            let n = decoder.feed(rest);
            rest = &rest[n..];
            while let Some(packet) = decoder.next_packet() {
                let packet = packet.unwrap();
                let status = packet.status().unwrap();
                decoded.push((status.id, status.error, status.data.to_vec()));
            }
        }
    }
    let expected: Vec<_> =
        statuses.iter().map(|(r, _)| (num::<u8>(&r[1]), num::<u8>(&r[2]), hex(&r[3]))).collect();
    assert_eq!(decoded, expected);
    assert_eq!(decoder.stats().dropped_bytes, 0);
}
