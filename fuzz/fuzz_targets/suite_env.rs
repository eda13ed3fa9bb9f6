//! The library halves of a benchmark suite file. `Suite` itself lives in the `ieve` binary
//! crate (`src/bench/suite.rs`), which a fuzz target cannot link; this target runs the same
//! serde types and checks its `validate` runs: `env` as `ieve_sim::env::EnvSpec` (embodiment,
//! camera, metrics) and each variant's agent config (`IeveConfig`, `ModIinConfig`).
#![no_main]

use ieve_agent::IeveConfig;
use ieve_agent::mod_iin::ModIinConfig;
use ieve_sim::env::EnvSpec;
use libfuzzer_sys::fuzz_target;

mod common;
use serde_json::Value;

fuzz_target!(|data: &[u8]| {
    let Ok(suite) = serde_json::from_slice::<Value>(data) else {
        return;
    };
    if let Some(env) = suite.get("env") {
        if let Ok(env) = serde_json::from_value::<EnvSpec>(env.clone()) {
            let _ = env.embodiment.validate();
            let _ = env.camera.validate();
            let _ = env.metrics.validate();
        }
    }
    let variants = suite.get("variants").and_then(Value::as_array);
    for agent in variants
        .into_iter()
        .flatten()
        .filter_map(|v| v.get("agent"))
    {
        let config = agent.get("config").cloned().unwrap_or(Value::Null);
        match agent.get("kind").and_then(Value::as_str) {
            Some("ieve") => {
                if let Ok(c) = serde_json::from_value::<IeveConfig>(config) {
                    let _ = c.validate("fuzz");
                }
            }
            Some("mod-iin") => {
                if let Ok(c) = serde_json::from_value::<ModIinConfig>(config) {
                    let _ = c.validate();
                }
            }
            _ => {}
        }
    }
});
