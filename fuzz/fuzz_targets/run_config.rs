//! An agent configuration as `ieve run --agent ieve --config FILE` takes it: `IeveConfig::read`,
//! then the one-variant suite the command runs (`Suite::single`, which validates the agent in
//! its environment: the matcher's input against the camera and the goal image).
#![no_main]

use ieve_agent::IeveConfig;
use ieve_bench::agents::AgentSpec;
use ieve_bench::suite::Suite;
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("fuzz.run-config.json", data);
    let Ok(config) = IeveConfig::read(&path) else {
        return;
    };
    let _ = Suite::single(
        "ieve",
        "IEVE",
        String::new(),
        std::path::Path::new("episodes"),
        Default::default(),
        AgentSpec::Ieve { config },
    );
});
