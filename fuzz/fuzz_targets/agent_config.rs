//! An IEVE agent configuration through `IeveConfig::read` (serde + `validate`).
#![no_main]

use ieve_agent::IeveConfig;
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("fuzz.config.json", data);
    let _ = IeveConfig::read(&path);
});
