//! A segmentation dataset's `index.jsonl` (what `ieve seg evaluate` reads first) through the
//! strict JSON-lines reader into `DatasetFrame`s.
#![no_main]

use ieve_bench::segmentation::DatasetFrame;
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("fuzz.index.jsonl", data);
    let _ = ieve_io::jsonl::read_strict::<DatasetFrame>(&path);
});
