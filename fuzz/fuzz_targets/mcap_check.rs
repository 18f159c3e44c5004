//! cargo-fuzz target for the MCAP checker (`ridesim inspect`): any bytes must give a
//! `FileCheck`, never a panic or an allocation of what a length merely claims.
//!
//! Run (nightly only, which this project's build machine cannot fetch):
//! `cargo +nightly fuzz run mcap_check -- -rss_limit_mb=2048 -max_len=1000000`
//! from the workspace root. CI runs the seeded mutation test instead:
//! `cargo test --release -p ridesim-record --test mutations`.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let check = ridesim_record::check_bytes(data);
    // Every error is one line.
    assert!(check.errors.iter().all(|e| !e.contains('\n')));
});
