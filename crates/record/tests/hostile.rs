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

/// A reader that counts the bytes it hands out.
struct Counted<R> {
    inner: R,
    read: u64,
}

impl<R: std::io::Read> std::io::Read for Counted<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.read += n as u64;
        Ok(n)
    }
}

#[test]
fn a_stream_that_is_not_mcap_is_refused_from_its_first_bytes() {
    // `inspect /dev/urandom` or `/dev/zero` (devices, read as streams): endless data that is
    // not MCAP. The magic is checked after 8 bytes, nothing more is read.
    for byte in [0x00, 0x5a, 0x89] {
        let mut endless = Counted {
            inner: std::io::repeat(byte),
            read: 0,
        };
        let c = FileCheck::check_stream(&mut endless).unwrap();
        assert_eq!(endless.read, 8, "{byte:#x}");
        assert_eq!(c.size_bytes, 8);
        assert!(has_error(&c, "Bad magic"), "{byte:#x}: {:?}", c.errors);
    }
    // Shorter than the magic, or empty: the same findings as the file.
    for data in [&b""[..], b"\x89MC", b"hello world, not MCAP"] {
        let c = FileCheck::check_stream(data).unwrap();
        let f = check_bytes(&data[..data.len().min(8)]);
        assert!(!c.is_ok());
        assert_eq!(c.errors, f.errors, "{data:?}");
    }
    // A real recording through a stream still reads whole.
    let bytes = small_file();
    let mut stream = Counted {
        inner: &bytes[..],
        read: 0,
    };
    let c = FileCheck::check_stream(&mut stream).unwrap();
    assert!(c.is_ok(), "{:?}", c.errors);
    assert_eq!(stream.read, bytes.len() as u64);
    if std::path::Path::new("/dev/urandom").exists() {
        let t = Instant::now();
        let c = check_file(std::path::Path::new("/dev/urandom")).unwrap();
        assert!(has_error(&c, "Bad magic"), "{:?}", c.errors);
        assert_eq!(c.size_bytes, 8);
        // Not a timing assertion on the work (8 bytes are read): a generous sanity bound.
        assert!(t.elapsed() < Duration::from_secs(10));
    }
}

#[test]
fn files_read_into_memory_are_bounded_and_must_be_mcap() {
    use ridesim_record::{MAX_IN_MEMORY_BYTES, read_mcap_bytes};
    assert_eq!(MAX_IN_MEMORY_BYTES, 4 << 30);
    let dir = scratch("hostile_read_into_memory");
    let bytes = small_file();
    let good = dir.join("good.mcap");
    std::fs::write(&good, &bytes).unwrap();
    assert_eq!(read_mcap_bytes(&good, MAX_IN_MEMORY_BYTES).unwrap(), bytes);
    let err = |path: &std::path::Path, max: u64| {
        let e = read_mcap_bytes(path, max).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("cannot read MCAP file {}: ", path.display())),
            "{e}"
        );
        assert!(!e.contains('\n'), "{e}");
        e
    };
    // Larger than the limit: refused from its size.
    let e = err(&good, 100);
    assert!(
        e.ends_with(&format!(
            "{} bytes, more than the 0 MiB read into memory at most",
            bytes.len()
        )),
        "{e}"
    );
    // A sparse file of zeros within the limit (the magic is checked first: nothing allocated
    // for the rest), and one past it (refused from its size).
    for (name, size) in [("sparse_3g.mcap", 3u64 << 30), ("sparse_5g.mcap", 5 << 30)] {
        let path = dir.join(name);
        std::fs::File::create(&path).unwrap().set_len(size).unwrap();
        let e = err(&path, MAX_IN_MEMORY_BYTES);
        if size <= MAX_IN_MEMORY_BYTES {
            assert!(
                e.ends_with("not an MCAP file: it starts with 00 00 00 00 00 00 00 00 instead of the MCAP magic 89 4d 43 41 50 30 0d 0a"),
                "{e}"
            );
        } else {
            assert!(
                e.contains("more than the 4096 MiB read into memory at most"),
                "{e}"
            );
        }
    }
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    assert!(err(&empty, MAX_IN_MEMORY_BYTES).contains("it starts with no bytes (an empty file)"));
    assert!(err(&dir, MAX_IN_MEMORY_BYTES).ends_with("it is a directory"));
    assert!(err(&dir.join("missing.mcap"), MAX_IN_MEMORY_BYTES).contains("No such file"));
    // Devices: endless zeros are refused from their first 8 bytes.
    if std::path::Path::new("/dev/zero").exists() {
        let e = err(std::path::Path::new("/dev/zero"), MAX_IN_MEMORY_BYTES);
        assert!(e.contains("not an MCAP file: it starts with 00 00"), "{e}");
    }
    // A named pipe: read whole, within the limit.
    let fifo = dir.join("pipe.mcap");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        for (max, ok) in [(MAX_IN_MEMORY_BYTES, true), (bytes.len() as u64 - 1, false)] {
            let writer = {
                let (fifo, bytes) = (fifo.clone(), bytes.clone());
                // The reader may stop early (the limit): a broken pipe is fine.
                std::thread::spawn(move || {
                    let _ = std::fs::OpenOptions::new()
                        .write(true)
                        .open(&fifo)
                        .and_then(|mut f| f.write_all(&bytes));
                })
            };
            let got = read_mcap_bytes(&fifo, max);
            writer.join().unwrap();
            match got {
                Ok(b) => assert!(ok && b == bytes),
                Err(e) => assert!(
                    !ok && e.to_string().contains("read into memory at most"),
                    "{e}"
                ),
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
