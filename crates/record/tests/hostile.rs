//! Hostile input to the checker (issue 12): lengths and sizes that claim more than the file
//! holds are findings, not allocations; junk after the closing magic is an error; large
//! messages in compressed chunks are valid; pipes and sparse files are read within bounds.

use mcap::records::MessageHeader;
use ridesim_record::{FileCheck, check_bytes, check_file};
use std::collections::BTreeMap;
use std::io::{Cursor, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn has_error(c: &FileCheck, needle: &str) -> bool {
    c.errors.iter().any(|e| e.contains(needle))
}

/// A file written by the mcap crate: one JSON channel, `messages` of `payload` each.
fn mcap_file(compression: Option<mcap::Compression>, payloads: &[Vec<u8>]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .library("hostile-test")
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let schema = w.add_schema("big", "jsonschema", b"{}").unwrap();
    let ch = w
        .add_channel(schema, "/big", "json", &BTreeMap::new())
        .unwrap();
    for (k, p) in payloads.iter().enumerate() {
        let t = 1_000_000_000 + k as u64;
        let h = MessageHeader {
            channel_id: ch,
            sequence: k as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h, p).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn json_string(content: impl Iterator<Item = u8>) -> Vec<u8> {
    let mut v = b"{\"data\":\"".to_vec();
    v.extend(content);
    v.extend_from_slice(b"\"}");
    v
}

/// Pseudo-random hex digits (xorshift), compressing about 2:1.
fn noise(n: usize) -> impl Iterator<Item = u8> {
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    (0..n).map(move |_| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        b"0123456789abcdef"[(x & 15) as usize]
    })
}

fn small_file() -> Vec<u8> {
    mcap_file(Some(mcap::Compression::Zstd), &[json_string(noise(10))])
}

/// The chunk indexes of a valid file.
fn chunk_offsets(bytes: &[u8]) -> Vec<usize> {
    mcap::Summary::read(bytes)
        .unwrap()
        .unwrap()
        .chunk_indexes
        .iter()
        .map(|c| c.chunk_start_offset as usize)
        .collect()
}

fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut v = vec![opcode];
    v.extend_from_slice(&(body.len() as u64).to_le_bytes());
    v.extend_from_slice(body);
    v
}

/// Magic and a header record (empty profile, library "x").
fn magic_and_header() -> Vec<u8> {
    let mut v = mcap::MAGIC.to_vec();
    v.extend(record(0x01, &[0, 0, 0, 0, 1, 0, 0, 0, b'x']));
    v
}

#[test]
fn junk_after_the_closing_magic_is_an_error() {
    let bytes = small_file();
    assert!(
        check_bytes(&bytes).is_ok(),
        "{:?}",
        check_bytes(&bytes).errors
    );
    for junk in [&b"x"[..], b"junk after the file", &[0u8; 4096]] {
        let mut bad = bytes.clone();
        bad.extend_from_slice(junk);
        let c = check_bytes(&bad);
        let needle = format!(
            "{} bytes after the closing magic (at offset {})",
            junk.len(),
            bytes.len()
        );
        assert!(c.errors.contains(&needle), "{needle}: {:?}", c.errors);
        assert_eq!(c.errors.len(), 1, "{:?}", c.errors);
    }
    // A second copy of the whole file after the first one.
    let mut twice = bytes.clone();
    twice.extend_from_slice(&bytes);
    assert!(has_error(
        &check_bytes(&twice),
        "bytes after the closing magic"
    ));
}

#[test]
fn large_messages_in_compressed_chunks_are_valid() {
    // 6 MB messages: one of noise (the chunk is about 3 MB), one of a single repeated byte (the
    // whole file is a few KB: the message is over a thousand times the file's size).
    for payload in [
        json_string(noise(6_000_000)),
        json_string(std::iter::repeat_n(b'a', 6_000_000)),
    ] {
        for compression in [
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
            None,
        ] {
            let bytes = mcap_file(compression, &[payload.clone(), json_string(noise(100))]);
            let c = check_bytes(&bytes);
            assert!(
                c.is_ok() && c.warnings.is_empty(),
                "{compression:?}, {} bytes: {:?} {:?}",
                bytes.len(),
                c.errors,
                c.warnings
            );
            assert_eq!(c.message_count, 2);
        }
    }
}

#[test]
fn chunk_sizes_beyond_the_limits_are_findings() {
    let bytes = small_file();
    let chunk = chunk_offsets(&bytes)[0];
    // The uncompressed_size field: after opcode and length, start and end time.
    let at = chunk + 9 + 16;
    for (claim, needle) in [
        (1u64 << 40, "over the checker's limit of 256 MiB"),
        (u64::MAX, "over the checker's limit of 256 MiB"),
        (200 << 20, "more than it can hold (ratio 32768)"),
    ] {
        let mut bad = bytes.clone();
        bad[at..at + 8].copy_from_slice(&claim.to_le_bytes());
        let start = Instant::now();
        let c = check_bytes(&bad);
        assert!(start.elapsed() < Duration::from_secs(1));
        assert!(c.errors[0].starts_with("reading failed"), "{:?}", c.errors);
        assert!(has_error(&c, needle), "{claim}: {:?}", c.errors);
    }
    // A claim within the limits that the data does not fill.
    let mut bad = bytes.clone();
    let real = u64::from_le_bytes(bad[at..at + 8].try_into().unwrap());
    bad[at..at + 8].copy_from_slice(&(real + 1000).to_le_bytes());
    assert!(
        has_error(&check_bytes(&bad), "the header says"),
        "{:?}",
        check_bytes(&bad).errors
    );
    // An unknown compression of the same length.
    let mut bad = bytes.clone();
    let name = bad.windows(4).position(|w| w == b"zstd").unwrap();
    bad[name..name + 4].copy_from_slice(b"zzzz");
    assert!(has_error(
        &check_bytes(&bad),
        "unsupported compression \"zzzz\""
    ));
}

#[test]
fn a_message_index_claiming_billions_of_entries_is_reported_at_once() {
    let bytes = small_file();
    // The message index after the chunk: its records' byte length claims 2^32 - 16 bytes,
    // 268 million entries, in a record of a few dozen bytes.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mi = *summary.chunk_indexes[0]
        .message_index_offsets
        .values()
        .next()
        .unwrap() as usize;
    let mut bad = bytes.clone();
    bad[mi + 9 + 2..mi + 9 + 6].copy_from_slice(&(u32::MAX - 15).to_le_bytes());
    let start = Instant::now();
    let c = check_bytes(&bad);
    assert!(start.elapsed() < Duration::from_secs(1));
    assert!(has_error(&c, "malformed message index"), "{:?}", c.errors);
}

#[test]
fn sparse_files_claiming_gigabytes_allocate_nothing_of_it() {
    let dir = scratch("hostile_sparse");
    // A 4 GiB attachment claimed by a 4 GiB sparse file (no disk used): over the record limit.
    let path = dir.join("attachment.mcap");
    let mut head = magic_and_header();
    head.push(0x09);
    head.extend_from_slice(&(4u64 << 30).to_le_bytes());
    let mut f = std::fs::File::create(&path).unwrap();
    f.write_all(&head).unwrap();
    f.set_len((4u64 << 30) + 100).unwrap();
    drop(f);
    let start = Instant::now();
    let c = check_file(&path).unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
    assert!(c.errors[0].starts_with("reading failed"), "{:?}", c.errors);
    assert!(
        has_error(&c, "too large") || has_error(&c, "4294967296"),
        "{:?}",
        c.errors
    );

    // 2^32 message index entries (64 GiB) claimed in a 64 GiB sparse file.
    let path = dir.join("index.mcap");
    let mut head = magic_and_header();
    head.push(0x07);
    head.extend_from_slice(&(6 + (16u64 << 32)).to_le_bytes());
    head.extend_from_slice(&1u16.to_le_bytes());
    head.extend_from_slice(&u32::MAX.to_le_bytes());
    let mut f = std::fs::File::create(&path).unwrap();
    f.write_all(&head).unwrap();
    f.set_len((16u64 << 32) + 200).unwrap();
    drop(f);
    let start = Instant::now();
    let c = check_file(&path).unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
    assert!(c.errors[0].starts_with("reading failed"), "{:?}", c.errors);

    // 100 MB of zeros after a valid start: the reserved opcode 0 stops the reading at once.
    let path = dir.join("zeros.mcap");
    let mut f = std::fs::File::create(&path).unwrap();
    f.write_all(&magic_and_header()).unwrap();
    f.set_len(100_000_000).unwrap();
    drop(f);
    let start = Instant::now();
    let c = check_file(&path).unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
    assert!(
        has_error(&c, "reserved opcode 0x00 at offset"),
        "{:?}",
        c.errors
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_record_longer_than_the_file_is_not_allocated() {
    // Every length a record can claim, in a file of a few hundred bytes.
    let bytes = small_file();
    for claim in [bytes.len() as u64, 1 << 20, 1 << 28, 1 << 32, u64::MAX] {
        let mut bad = bytes.clone();
        bad[9..17].copy_from_slice(&claim.to_le_bytes());
        let c = check_bytes(&bad);
        assert!(
            c.errors[0].starts_with("reading failed"),
            "{claim}: {:?}",
            c.errors
        );
    }
}

#[test]
fn pipes_and_streams_are_read_into_memory() {
    let bytes = small_file();
    let c = FileCheck::check_stream(&bytes[..]).unwrap();
    assert!(c.is_ok(), "{:?}", c.errors);
    assert_eq!(c.size_bytes, bytes.len() as u64);
    // A named pipe: not seekable, read whole through check_file.
    let dir = scratch("hostile_fifo");
    let fifo = dir.join("pipe.mcap");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let writer = {
            let (fifo, bytes) = (fifo.clone(), bytes.clone());
            std::thread::spawn(move || std::fs::write(&fifo, &bytes).unwrap())
        };
        let c = check_file(&fifo).unwrap();
        writer.join().unwrap();
        assert!(c.is_ok(), "{:?}", c.errors);
        assert_eq!(c.size_bytes, bytes.len() as u64);
    } else {
        eprintln!("note: mkfifo unavailable, the named-pipe case is skipped");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn limits_are_stated() {
    assert_eq!(FileCheck::MAX_RECORD_BYTES, 256 << 20);
    assert_eq!(FileCheck::MAX_CHUNK_UNCOMPRESSED_BYTES, 256 << 20);
    assert_eq!(FileCheck::MAX_ZSTD_RATIO, 32_768);
    assert_eq!(FileCheck::MAX_LZ4_RATIO, 256);
    assert_eq!(FileCheck::MAX_DECOMPRESSION_RATIO, 1024);
    assert_eq!(FileCheck::MAX_RECORDS, 1 << 27);
    assert_eq!(FileCheck::MAX_STREAM_BYTES, 1 << 30);
}
