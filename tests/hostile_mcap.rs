//! `ridesim inspect` on hostile input (issue 12), end to end: truncated and padded files, junk,
//! empty and non-MCAP files, directories, missing and unreadable paths, huge claimed lengths,
//! sparse files of gigabytes, pipes through `-`. Each case asserts the exit code (0 for a valid
//! file, 2 for a failed check or bad input), one line on stderr, no panic, and that nothing was
//! created or left behind in its scratch folder.

use crate::util::{Run, assert_bad_input, ridesim, scratch};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// A valid recording from `ridesim drive --mcap` (made once).
fn valid() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let dir = scratch("hostile_mcap_base");
        let path = dir.join("drive.mcap");
        let run = ridesim(&[
            "drive",
            "--class",
            "C",
            "--speed-kmh",
            "72",
            "--length-m",
            "100",
            "--mcap",
            path.to_str().unwrap(),
        ]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        std::fs::read(&path).unwrap()
    })
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Runs `ridesim inspect ARG` in `dir` (as its working directory) and checks that the folder
/// holds the same files afterwards.
fn inspect_in(dir: &Path, arg: &str, stdin: Stdio) -> Run {
    let before = listing(dir);
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(["inspect", arg])
        .current_dir(dir)
        .stdin(stdin)
        .output()
        .expect("spawn ridesim");
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "{arg}: took {:?}",
        start.elapsed()
    );
    assert_eq!(listing(dir), before, "{arg}: files created or removed");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A scratch folder holding `bytes` as `name`.
fn case(folder: &str, name: &str, bytes: &[u8]) -> (PathBuf, PathBuf) {
    let dir = scratch(folder);
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    (dir, path)
}

fn assert_ok(run: &Run) {
    assert_eq!(
        run.code, 0,
        "stdout: {}\nstderr: {}",
        run.stdout, run.stderr
    );
    assert!(
        run.stdout.contains("result: OK (0 errors"),
        "{}",
        run.stdout
    );
    assert!(run.stderr.trim().is_empty(), "{}", run.stderr);
}

/// Spawns `ridesim inspect -` with `bytes` written to its standard input from a thread.
fn inspect_pipe(dir: &Path, bytes: Vec<u8>) -> Run {
    let before = listing(dir);
    let mut child = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(["inspect", "-"])
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // The reader may stop early (limit reached): a broken pipe is fine.
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&bytes);
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert_eq!(listing(dir), before, "files created or removed");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

#[test]
fn a_valid_file_passes() {
    let (dir, _) = case("hostile_valid", "ok.mcap", valid());
    assert_ok(&inspect_in(&dir, "ok.mcap", Stdio::null()));
}

#[test]
fn standard_input_through_a_pipe_and_a_redirect() {
    let (dir, path) = case("hostile_stdin", "ok.mcap", valid());
    // `cat ok.mcap | ridesim inspect -`
    let run = inspect_pipe(&dir, valid().to_vec());
    assert_ok(&run);
    assert!(run.stdout.contains("file: - ("), "{}", run.stdout);
    // `ridesim inspect - < ok.mcap` and `ridesim inspect /dev/stdin < ok.mcap`
    for arg in ["-", "/dev/stdin"] {
        let f = std::fs::File::open(&path).unwrap();
        assert_ok(&inspect_in(&dir, arg, Stdio::from(f)));
    }
    // `ridesim inspect /dev/stdin` fed by a pipe
    let mut child = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(["inspect", "/dev/stdin"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let bytes = valid().to_vec();
    let writer = std::thread::spawn(move || stdin.write_all(&bytes).unwrap());
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn bad_data_on_standard_input() {
    let dir = scratch("hostile_stdin_bad");
    // Empty, garbage, a truncated file, junk appended.
    let mut junk = valid().to_vec();
    junk.extend_from_slice(b"junk");
    for (bytes, needle) in [
        (Vec::new(), "check(s) failed"),
        (b"not an mcap file".to_vec(), "check(s) failed"),
        (valid()[..valid().len() / 2].to_vec(), "reading failed"),
        (junk, "4 bytes after the closing magic"),
    ] {
        let run = inspect_pipe(&dir, bytes);
        assert_bad_input(&run, &[needle]);
    }
    // An empty standard input from /dev/null.
    let run = inspect_in(&dir, "-", Stdio::null());
    assert_bad_input(&run, &["check(s) failed"]);
}

#[test]
fn a_pipe_beyond_the_memory_limit_is_one_line() {
    let dir = scratch("hostile_stdin_limit");
    // The MCAP magic, then zeros to 1 GiB + 1 byte: more than is read from a pipe.
    let mut bytes = vec![0u8; (1 << 30) + 1];
    bytes[..8].copy_from_slice(mcap::MAGIC);
    let run = inspect_pipe(&dir, bytes);
    assert_bad_input(&run, &["standard input", "more than 1024 MiB"]);
    assert!(run.stdout.is_empty(), "{}", run.stdout);
}

#[test]
fn a_stream_that_is_not_mcap_is_refused_from_its_magic() {
    // 1 GiB + 1 byte of zeros through a pipe: not MCAP, said after its first 8 bytes (the
    // writer then meets a closed pipe), not after reading 1 GiB.
    let dir = scratch("hostile_stdin_not_mcap");
    let start = Instant::now();
    let run = inspect_pipe(&dir, vec![0u8; (1 << 30) + 1]);
    assert_bad_input(&run, &["-: ", "check(s) failed", "Bad magic"]);
    assert!(!run.stderr.contains("MiB"), "{}", run.stderr);
    eprintln!("1 GiB of zeros on a pipe refused in {:?}", start.elapsed());
    // Devices: endless random bytes or zeros (`inspect` once read 1 GiB of /dev/urandom
    // first, 12.9 s, then said "more than 1024 MiB").
    for device in ["/dev/urandom", "/dev/zero"] {
        if !Path::new(device).exists() {
            continue;
        }
        let run = inspect_in(&dir, device, Stdio::null());
        assert_bad_input(&run, &[device, "check(s) failed", "Bad magic"]);
        assert!(run.stdout.contains("result: FAILED"), "{}", run.stdout);
        assert!(run.stdout.contains("(8 bytes)"), "{device}: {}", run.stdout);
    }
    // The same through standard input.
    let zero = std::fs::File::open("/dev/zero").unwrap();
    let run = inspect_in(&dir, "-", Stdio::from(zero));
    assert_bad_input(&run, &["check(s) failed", "Bad magic"]);
}

#[test]
fn empty_and_non_mcap_files() {
    for (name, bytes) in [
        ("empty.mcap", &b""[..]),
        ("text.mcap", b"hello, this is not an MCAP file\n"),
        ("magic.mcap", mcap::MAGIC),
        ("magic-twice.mcap", b"\x89MCAP0\r\n\x89MCAP0\r\n"),
        ("json.mcap", br#"{"not": "mcap"}"#),
    ] {
        let (dir, _) = case("hostile_nonmcap", name, bytes);
        let run = inspect_in(&dir, name, Stdio::null());
        assert_bad_input(&run, &["check(s) failed"]);
        assert!(
            run.stdout.contains("result: FAILED"),
            "{name}: {}",
            run.stdout
        );
    }
}

#[test]
fn directories_missing_and_unreadable_paths() {
    let dir = scratch("hostile_paths");
    std::fs::create_dir(dir.join("sub.mcap")).unwrap();
    std::fs::write(dir.join("file"), b"x").unwrap();
    for (arg, needles) in [
        ("sub.mcap", &["cannot open", "directory"][..]),
        (".", &["cannot open", "directory"]),
        ("missing.mcap", &["cannot open", "missing.mcap"]),
        ("file/inside.mcap", &["cannot open", "file/inside.mcap"]),
        ("", &[]),
    ] {
        let run = inspect_in(&dir, arg, Stdio::null());
        assert_bad_input(&run, needles);
    }
    // Unreadable: no read permission (root reads it anyway, then it is simply not MCAP).
    let locked = dir.join("locked.mcap");
    std::fs::write(&locked, b"secret").unwrap();
    let mut perms = std::fs::metadata(&locked).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o000);
    std::fs::set_permissions(&locked, perms).unwrap();
    let run = inspect_in(&dir, "locked.mcap", Stdio::null());
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert_bad_input(&run, &[]);
    // A character device: not seekable, empty.
    let run = inspect_in(&dir, "/dev/null", Stdio::null());
    assert_bad_input(&run, &["check(s) failed"]);
}

#[test]
fn truncated_files() {
    let bytes = valid();
    for keep in [
        1,
        7,
        8,
        9,
        20,
        100,
        bytes.len() / 2,
        bytes.len() - 8,
        bytes.len() - 1,
    ] {
        let (dir, _) = case("hostile_truncated", "cut.mcap", &bytes[..keep]);
        let run = inspect_in(&dir, "cut.mcap", Stdio::null());
        assert_bad_input(&run, &["check(s) failed"]);
    }
}

#[test]
fn junk_after_the_closing_magic() {
    for junk in [&b"\n"[..], b"junk", &[0u8; 1000]] {
        let mut bytes = valid().to_vec();
        bytes.extend_from_slice(junk);
        let (dir, _) = case("hostile_junk", "junk.mcap", &bytes);
        let run = inspect_in(&dir, "junk.mcap", Stdio::null());
        let needle = format!("{} bytes after the closing magic", junk.len());
        assert_bad_input(&run, &[needle.as_str()]);
    }
}

#[test]
fn huge_claimed_lengths() {
    let bytes = valid();
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let chunk = summary.chunk_indexes[0].chunk_start_offset as usize;
    let index = *summary.chunk_indexes[0]
        .message_index_offsets
        .values()
        .next()
        .unwrap() as usize;
    let patches: [(&str, usize, Vec<u8>); 6] = [
        ("header length", 9, (u64::MAX / 2).to_le_bytes().to_vec()),
        (
            "chunk length",
            chunk + 1,
            (1u64 << 60).to_le_bytes().to_vec(),
        ),
        (
            "chunk uncompressed size",
            chunk + 9 + 16,
            (1u64 << 40).to_le_bytes().to_vec(),
        ),
        (
            "chunk compression length",
            chunk + 9 + 28,
            u32::MAX.to_le_bytes().to_vec(),
        ),
        (
            "message index entries",
            index + 9 + 2,
            (u32::MAX - 15).to_le_bytes().to_vec(),
        ),
        ("header profile length", 17, u32::MAX.to_le_bytes().to_vec()),
    ];
    for (what, at, patch) in patches {
        let mut bad = bytes.to_vec();
        bad[at..at + patch.len()].copy_from_slice(&patch);
        let (dir, _) = case("hostile_lengths", "long.mcap", &bad);
        let run = inspect_in(&dir, "long.mcap", Stdio::null());
        assert_bad_input(&run, &["check(s) failed"]);
        assert!(!run.stderr.contains("memory"), "{what}: {}", run.stderr);
    }
}

#[test]
fn sparse_files_of_zeros_and_of_gigabyte_claims() {
    let dir = scratch("hostile_sparse_cli");
    // 100 MB of zeros, sparse (no disk used).
    let zeros = dir.join("zeros.mcap");
    std::fs::File::create(&zeros)
        .unwrap()
        .set_len(100_000_000)
        .unwrap();
    let run = inspect_in(&dir, "zeros.mcap", Stdio::null());
    assert_bad_input(&run, &["check(s) failed", "magic"]);
    // A valid start, then an attachment claiming 4 GiB in a 4 GiB sparse file.
    let claim = dir.join("claim.mcap");
    let mut head =
        valid()[..9 + 8 + u64::from_le_bytes(valid()[9..17].try_into().unwrap()) as usize].to_vec();
    head.push(0x09);
    head.extend_from_slice(&(4u64 << 30).to_le_bytes());
    let mut f = std::fs::File::create(&claim).unwrap();
    f.write_all(&head).unwrap();
    f.set_len((4u64 << 30) + 64).unwrap();
    drop(f);
    let run = inspect_in(&dir, "claim.mcap", Stdio::null());
    assert_bad_input(&run, &["check(s) failed", "reading failed"]);
    // Zeros after a valid start: the reserved opcode 0.
    let tail = dir.join("tail.mcap");
    let mut f = std::fs::File::create(&tail).unwrap();
    f.write_all(&valid()[..valid().len() / 3]).unwrap();
    f.set_len(100_000_000).unwrap();
    drop(f);
    let run = inspect_in(&dir, "tail.mcap", Stdio::null());
    assert_bad_input(&run, &["check(s) failed"]);
}

#[test]
fn a_named_pipe_is_read_whole() {
    let dir = scratch("hostile_fifo_cli");
    let fifo = dir.join("pipe.mcap");
    if !Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success())
    {
        eprintln!("note: mkfifo unavailable, skipped");
        return;
    }
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::write(&fifo, valid()).unwrap())
    };
    assert_ok(&inspect_in(&dir, "pipe.mcap", Stdio::null()));
    writer.join().unwrap();
}
