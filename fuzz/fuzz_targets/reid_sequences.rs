//! A re-ID evaluation folder (`eval.json` + `pairs.jsonl`, per-view pairs or approach
//! sequences) through `PairSet::read`, then what `ieve reid calibrate` asks of it first: its
//! levels against itself, the house overlap rule, and its ω samples. The input is the two files
//! joined by a NUL byte (`eval.json`, then `pairs.jsonl`).
#![no_main]

use ieve_reid::calibrate::{Omega, PairSet, disjoint_houses};
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let (eval, pairs) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &b""[..]),
    };
    let dir = common::scratch().join("reid");
    common::write("reid/eval.json", eval);
    common::write("reid/pairs.jsonl", pairs);
    let Ok(set) = PairSet::read(&dir) else {
        return;
    };
    let _ = set.common_levels(&set);
    // The same folder as train and val is refused whenever it holds a pair.
    assert!(disjoint_houses(&set, &set).is_err() || set.pairs.is_empty());
    for o in Omega::ALL {
        let _ = set.samples(o, false);
        let _ = set.samples(o, true);
    }
});
