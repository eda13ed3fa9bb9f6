//! Benchmark suite files (`--suite FILE.json`): `ieve_bench::suite::Suite::parse`, which reads
//! the JSON and validates it (format, variant names, every agent's configuration, the
//! orderings, the environment's embodiment, camera and metrics), as `ieve bench run` does.
#![no_main]

use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = ieve_bench::suite::Suite::parse(text, "fuzz.json");
});
