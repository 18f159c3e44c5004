//! Hostile input, round two (issue 27), for the outputs: report-folder locks that a failed
//! write cannot leave empty, shard results checked before a merge, user names escaped in
//! report.md, an old report that cannot be removed, and the flags that took odd values. Each
//! case runs the real binary and asserts the exit code, one line on stderr and what is left in
//! its folder (docs/reliability.md).

use crate::util::{Run, TINY, names, ridesim, scratch};
use std::path::Path;
use std::process::Command;

/// Asserts a clean failure with `code`: one line on stderr holding every needle, no panic.
fn one_line(case: &str, run: &Run, code: i32, needles: &[&str]) {
    assert_eq!(run.code, code, "{case}: exit code (stderr: {})", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{case}: {}", run.stderr);
    let lines = run.stderr.lines().filter(|l| !l.trim().is_empty()).count();
    assert_eq!(lines, 1, "{case}: one line: {}", run.stderr);
    for n in needles {
        assert!(
            run.stderr.contains(n),
            "{case}: lacks `{n}`: {}",
            run.stderr
        );
    }
}

/// Runs the binary through `sh -c` after `ulimit -f BLOCKS` (a file-size limit: the next
/// write past it fails with EFBIG, as a full disk fails with ENOSPC).
fn with_file_limit(blocks: u32, args: &[&str]) -> Run {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let script = format!(
        "ulimit -f {blocks}; exec '{}' {}",
        env!("CARGO_BIN_EXE_ridesim"),
        quoted.join(" ")
    );
    let out = Command::new("sh").args(["-c", &script]).output().unwrap();
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Writes the tiny study's single shard file (`--shard 0/1`) into `dir` and returns its path.
fn one_shard(dir: &Path) -> std::path::PathBuf {
    let shard = dir.join("shards/s0.json");
    std::fs::create_dir_all(shard.parent().unwrap()).unwrap();
    let mut args = vec![
        "compare",
        "--shard",
        "0/1",
        "--out",
        shard.to_str().unwrap(),
    ];
    args.extend_from_slice(&TINY);
    let run = ridesim(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    shard
}

#[test]
fn a_lock_that_cannot_be_written_is_not_left_behind() {
    // The repro: a merge whose disk is full when it takes the folder's lock left an empty
    // `.rep.lock` that refused every later run. Now the lock is written whole or not at all.
    let dir = scratch("hostile2_lock");
    let shard = one_shard(&dir);
    let out = dir.join("rep");
    let merge = [
        "compare",
        "merge",
        shard.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let run = with_file_limit(0, &merge);
    one_line(
        "merge with no room",
        &run,
        1,
        &["lock file", "File too large"],
    );
    assert_eq!(names(&dir), ["shards"], "nothing left behind");
    // After freeing the space, the next run takes the lock and writes the report.
    let run = ridesim(&merge);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(out.join("report.md").is_file());
    assert_eq!(names(&dir), ["rep", "shards"]);
    // A lock naming no process (as older versions could leave one): being written for a
    // moment, so refused while fresh; stale once older than 10 s, and then taken over.
    let lock = dir.join(".rep.lock");
    std::fs::write(&lock, "").unwrap();
    let mut forced = merge.to_vec();
    forced.push("--force");
    let run = ridesim(&forced);
    one_line(
        "fresh empty lock",
        &run,
        2,
        &["another ridesim run", "names no process"],
    );
    let old = std::time::SystemTime::now() - std::time::Duration::from_secs(60);
    std::fs::File::options()
        .write(true)
        .open(&lock)
        .unwrap()
        .set_modified(old)
        .unwrap();
    let run = ridesim(&forced);
    assert_eq!(
        run.code, 0,
        "a stale empty lock is taken over: {}",
        run.stderr
    );
    // A lock whose process is gone, and one whose process id now belongs to another process
    // (the start time differs), are stale too.
    for text in ["4000000000 5\n", &format!("{} 1\n", std::process::id())] {
        std::fs::write(&lock, text).unwrap();
        let run = ridesim(&forced);
        assert_eq!(run.code, 0, "{text:?}: {}", run.stderr);
    }
    assert_eq!(names(&dir), ["rep", "shards"]);
}

#[test]
fn damaged_shard_results_are_refused_by_the_merge() {
    let dir = scratch("hostile2_shard_rows");
    let shard = one_shard(&dir);
    let text = std::fs::read_to_string(&shard).unwrap();
    let out = dir.join("rep");
    let merge_of = |edited: &str| {
        std::fs::write(&shard, edited).unwrap();
        ridesim(&[
            "compare",
            "merge",
            shard.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    // One digit of one result changed, as a flipped bit in storage would.
    let at = text.find("\"dlc\": 0.").unwrap() + 7;
    let mut flipped = text.clone().into_bytes();
    flipped[at + 2] = if flipped[at + 2] == b'3' { b'4' } else { b'3' };
    let run = merge_of(std::str::from_utf8(&flipped).unwrap());
    one_line(
        "flipped digit",
        &run,
        2,
        &["s0.json", "results have digest"],
    );
    // A value set to −1e308 (the issue's repro).
    let end = at + text[at..].find([',', '\n']).unwrap();
    let edited = format!("{}-1e308{}", &text[..at], &text[end..]);
    let run = merge_of(&edited);
    one_line("dlc -1e308", &run, 2, &["s0.json", "digest"]);
    assert_eq!(names(&dir), ["shards"], "no report, no temporaries");
    // The file as written merges.
    let run = merge_of(&text);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn user_names_in_report_md_stay_text() {
    let dir = scratch("hostile2_md_escape");
    let vehicle = ridesim(&["preset", "vehicle"]).stdout;
    let mut v: serde_json::Value = serde_json::from_str(&vehicle).unwrap();
    let payloads = [
        "<script>alert(1)</script>",
        "<img src=x onerror=alert(2)>",
        "</style><!--",
        "x`<b onmouseover=alert(3)>`",
    ];
    v["name"] = payloads[0].into();
    v["tires"]["front"]["name"] = payloads[1].into();
    v["tires"]["rear"]["name"] = payloads[2].into();
    std::fs::write(dir.join("v.json"), v.to_string()).unwrap();
    let models = ridesim(&["preset", "models"]).stdout;
    let mut m: serde_json::Value = serde_json::from_str(&models).unwrap();
    let rung = m
        .as_array_mut()
        .and_then(|a| a.iter_mut().find(|r| r["name"] == "paper"))
        .expect("the preset models list the paper rung");
    rung["name"] = payloads[3].into();
    rung["description"] = payloads[1].into();
    std::fs::write(
        dir.join("m.json"),
        serde_json::Value::Array(vec![rung.clone()]).to_string(),
    )
    .unwrap();
    let out = dir.join("rep");
    let run = ridesim(&[
        "compare",
        "--vehicle",
        dir.join("v.json").to_str().unwrap(),
        "--models",
        dir.join("m.json").to_str().unwrap(),
        "--classes",
        "C",
        "--speeds-kmh",
        "50",
        "--seeds",
        "1",
        "--length-m",
        "300",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for p in ["<script>", "<img", "</style>", "<!--", "<b "] {
        // In Markdown every `<` of a name is escaped (`\<`), so no tag can open.
        for (at, _) in md.match_indices(p) {
            assert!(
                md[..at].ends_with('\\'),
                "report.md holds raw `{p}` at {at}"
            );
        }
    }
    for p in [
        "<script>alert",
        "<img src=x",
        "</style><!--",
        "<b onmouseover",
    ] {
        assert!(!html.contains(p), "report.html holds raw `{p}`");
    }
    // The names are there, escaped: as text in Markdown, and as the text itself in HTML.
    assert!(
        md.contains(r"\<script\>alert(1)\</script\>"),
        "vehicle name"
    );
    assert!(md.contains(r"\<img src=x onerror=alert(2)\>"), "front tire");
    assert!(
        md.contains(r"x\`\<b onmouseover=alert(3)\>\`"),
        "model name"
    );
    assert!(
        html.contains("&lt;img src=x onerror=alert(2)&gt;"),
        "front tire in HTML"
    );
    assert!(
        html.contains("x`&lt;b onmouseover=alert(3)&gt;`"),
        "model name in HTML"
    );
    // report.html has its own one inline script (the figure check) and no other.
    assert_eq!(html.matches("<script>").count(), 1);
}

#[test]
fn an_old_report_that_cannot_be_removed_is_refused_before_anything_moves() {
    let dir = scratch("hostile2_immutable");
    let out = dir.join("rep");
    let mut args = vec!["compare", "--out", out.to_str().unwrap(), "--force"];
    args.extend_from_slice(&TINY);
    let run = ridesim(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let before = std::fs::read(out.join("report.md")).unwrap();
    // An immutable file (root too cannot remove it) or, without root, a read-only folder.
    let locked = out.join("report.md");
    let immutable = Command::new("chattr")
        .arg("+i")
        .arg(&locked)
        .status()
        .is_ok_and(|s| s.success());
    if !immutable {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o555)).unwrap();
    }
    let run = ridesim(&args);
    if immutable {
        let _ = Command::new("chattr").arg("-i").arg(&locked).status();
    } else {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    if !immutable && run.code == 0 {
        // Neither an immutable file nor a folder closed to us (root without chattr): nothing
        // here can be made unremovable.
        println!(
            "SKIPPED an_old_report_that_cannot_be_removed: no immutable files here (chattr failed) and root ignores a read-only folder"
        );
        return;
    }
    one_line(
        "locked old report",
        &run,
        1,
        &["cannot replace output folder", "cannot be removed"],
    );
    assert_eq!(
        names(&dir),
        ["rep"],
        "no .rep.old-PID, no temporary, no lock"
    );
    assert_eq!(
        std::fs::read(out.join("report.md")).unwrap(),
        before,
        "old report kept"
    );
}

#[test]
fn odd_flag_values_are_refused_in_one_line() {
    let dir = scratch("hostile2_flags");
    let d = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let mut shard_stdout = vec!["compare", "--shard", "0/3", "--out", "-"];
    shard_stdout.extend_from_slice(&TINY);
    one_line(
        "shard to stdout",
        &ridesim(&shard_stdout),
        2,
        &["--out -", "--shard"],
    );
    for bad in [" 1/3", "1/3 ", "+1/3", "1 / 3"] {
        let mut args = vec!["compare", "--shard", bad, "--out"];
        let out = d("s.json");
        args.push(&out);
        args.extend_from_slice(&TINY);
        one_line(bad, &ridesim(&args), 2, &["shard", "K/N"]);
    }
    for (bad, shown) in [
        ("1e308", "got 1e308"),
        ("1e-300", "got 1e-300"),
        ("0", "got 0"),
    ] {
        let run = ridesim(&["drive", "--live", "--live-speed", bad, "--length-m", "100"]);
        one_line(bad, &run, 2, &["live", shown]);
        assert!(run.stderr.len() < 300, "{}", run.stderr);
    }
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));
}

#[test]
fn a_full_disk_names_the_file_it_could_not_write() {
    let dir = scratch("hostile2_enospc_names");
    for flag in ["--timeseries", "--mcap"] {
        let out = dir.join("big.out");
        let run = with_file_limit(
            100,
            &["drive", "--length-m", "2000", flag, out.to_str().unwrap()],
        );
        one_line(
            flag,
            &run,
            1,
            &["File too large", &out.display().to_string()],
        );
        assert!(names(&dir).is_empty(), "{flag}: {:?}", names(&dir));
    }
}
