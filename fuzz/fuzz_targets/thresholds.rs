//! A switch-thresholds file through `SwitchThresholds::read`, then the curve it defines
//! evaluated at a few distances.
#![no_main]

use ieve_agent::thresholds::SwitchThresholds;
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("fuzz.thresholds.json", data);
    let Ok(t) = SwitchThresholds::read(&path) else {
        return;
    };
    for d_m in [0.0, 0.5, 1.0, 2.5, 10.0, 1e9] {
        let _ = t.upper_at(d_m);
    }
});
