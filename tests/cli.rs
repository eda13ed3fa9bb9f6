//! The command line where it runs without a terminal (a log file, a pipe, Slurm's `--output`):
//! progress comes as plain lines, never carriage-return redraws, and log records are collected
//! under `RUST_LOG` (the renderer's adapter line at `info`).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ieve() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ieve"));
    c.current_dir(repo()).env_remove("RUST_LOG");
    c
}

/// Runs `cmd` with stderr into a file (as `--output` or `2> log` would), returning stderr.
fn stderr_to_file(mut cmd: Command, log: &Path) -> String {
    let file = std::fs::File::create(log).unwrap();
    let status = cmd
        .stderr(Stdio::from(file))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    let text = std::fs::read_to_string(log).unwrap();
    assert!(status.success(), "{cmd:?}: {text}");
    text
}

fn assert_plain_lines(stderr: &str) {
    assert!(!stderr.contains('\r'), "a carriage return in {stderr:?}");
    assert!(!stderr.contains("\x1b["), "terminal escapes in {stderr:?}");
}

#[test]
fn run_progress_in_a_log_file_is_plain_lines() {
    let dir = tmp_dir("run");
    let mut cmd = ieve();
    cmd.args([
        "run",
        "--agent",
        "shortest-path",
        "--episodes",
        "scenes/smoke/episodes/smoke",
        "--limit",
        "3",
        "--out",
    ])
    .arg(dir.join("out"));
    let stderr = stderr_to_file(cmd, &dir.join("stderr.log"));
    assert_plain_lines(&stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("shortest-path: 1/3 episodes (33%), success ")),
        "{stderr}"
    );
    let last = lines
        .iter()
        .rev()
        .find(|l| l.starts_with("shortest-path: "));
    assert!(
        last.is_some_and(
            |l| l.starts_with("shortest-path: done, 3/3 episodes, success 1.00, 0 errors, ")
        ),
        "{stderr}"
    );
}

#[test]
fn bench_run_progress_through_a_pipe_is_plain_lines() {
    let dir = tmp_dir("bench");
    let suite = dir.join("suite.json");
    let json = serde_json::json!({
        "format": "ieve-bench-suite/1",
        "name": "cli-test",
        "description": "The two reference agents on two smoke episodes.",
        "default_episodes": "scenes/smoke/episodes/smoke",
        "env": { "max_steps": 150 },
        "variants": [
            { "name": "shortest-path", "label": "Shortest-path follower",
              "agent": { "kind": "shortest-path" } },
            { "name": "random", "label": "Random velocities", "agent": { "kind": "random" } }
        ]
    });
    std::fs::write(&suite, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    let out = ieve()
        .args(["bench", "run", "--threads", "1", "--limit", "2", "--suite"])
        .arg(&suite)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_plain_lines(&stderr);
    let progress: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("bench run cli-test shard 0/1: "))
        .collect();
    assert!(progress.len() >= 2, "{stderr}");
    assert!(
        progress.last().is_some_and(
            |l| l.contains("done, 4/4 episodes, Success@1m ") && l.contains(" errors, ")
        ),
        "{stderr}"
    );
}

#[test]
fn scene_generation_progress_in_a_log_file_is_plain_lines() {
    let dir = tmp_dir("scenes");
    let mut cmd = ieve();
    cmd.args([
        "scenes", "generate", "--split", "smoke", "--limit", "1", "--out",
    ])
    .arg(dir.join("out"));
    let stderr = stderr_to_file(cmd, &dir.join("stderr.log"));
    assert_plain_lines(&stderr);
    assert!(
        stderr
            .lines()
            .any(|l| l.starts_with("scenes generate smoke: done, 1/1 houses, ")),
        "{stderr}"
    );
}

#[test]
fn rust_log_info_shows_the_adapter_and_the_default_shows_no_info() {
    let dir = tmp_dir("log");
    let render = |rust_log: Option<&str>, name: &str| {
        let mut cmd = ieve();
        cmd.args(["render", "--scene", "scenes/smoke/smoke-000.glb", "--out"])
            .arg(dir.join(name));
        if let Some(v) = rust_log {
            cmd.env("RUST_LOG", v);
        }
        let out = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{stderr}");
        stderr
    };
    let info = render(Some("ieve_sim=info"), "info");
    assert!(
        info.lines()
            .any(|l| l.contains("INFO") && l.contains("adapter: ")),
        "{info}"
    );
    assert_plain_lines(&info);
    let default = render(None, "default");
    assert!(!default.contains("adapter: "), "{default}");
}
