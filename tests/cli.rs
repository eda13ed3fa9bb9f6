//! The command line where it runs without a terminal (a log file, a pipe, Slurm's `--output`):
//! progress comes as plain lines, never carriage-return redraws, and log records are collected
//! under `RUST_LOG` (the renderer's adapter line at `info`).

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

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
            .any(|l| l.starts_with("shortest-path: 1/3 episodes (33%), Success@1m ")),
        "{stderr}"
    );
    let last = lines
        .iter()
        .rev()
        .find(|l| l.starts_with("shortest-path: "));
    assert!(
        last.is_some_and(
            |l| l.starts_with("shortest-path: done, 3/3 episodes, Success@1m 1.00, 0 errors, ")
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

// Issue 19: reliability.

const SMOKE: &str = "scenes/smoke/episodes/smoke";

fn run_cmd(agent: &str, limit: usize, out: &Path) -> Command {
    let mut cmd = ieve();
    cmd.args(["run", "--agent", agent, "--episodes", SMOKE, "--limit"])
        .arg(limit.to_string())
        .arg("--out")
        .arg(out);
    cmd
}

/// Runs `cmd`, returning (exit code, stdout, stderr).
fn output(mut cmd: Command) -> (Option<i32>, String, String) {
    let out = cmd.output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `cmd` with files limited to `bytes` (writes past it fail with EFBIG instead of a signal).
fn with_file_size_limit(cmd: &mut Command, bytes: u64) {
    use std::os::unix::process::CommandExt;
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

#[test]
fn run_refuses_another_agent() {
    let dir = tmp_dir("another-agent");
    let out = dir.join("out");
    let (code, _, stderr) = output(run_cmd("shortest-path", 1, &out));
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stdout, stderr) = output(run_cmd("random", 1, &out));
    assert_eq!(code, Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains("plan.json: holds the results of another agent")
            && stderr.contains("variants[0].kind differs")
            && stderr.contains("use a new --out"),
        "{stderr}"
    );
    assert_eq!(lines(&out.join("episodes.jsonl")).len(), 1);
    // The same agent resumes.
    let (code, _, stderr) = output(run_cmd("shortest-path", 2, &out));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains("1 already done"), "{stderr}");
}

#[test]
fn run_stops_at_the_first_failed_write() {
    let dir = tmp_dir("failed-write");
    let out = dir.join("out");
    let log = out.join("episodes.jsonl");
    let (code, _, stderr) = output(run_cmd("shortest-path", 1, &out));
    assert_eq!(code, Some(0), "{stderr}");
    let before = lines(&log);
    // Room for a few more bytes of episodes.jsonl only (the other files are smaller).
    let size = std::fs::metadata(&log).unwrap().len();
    let mut cmd = run_cmd("shortest-path", 6, &out);
    cmd.env("RAYON_NUM_THREADS", "1");
    with_file_size_limit(&mut cmd, size + 10);
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("error: {}: File too large", log.display())),
        "{stderr}"
    );
    // It stopped there: no episode after the failed one was run.
    assert!(stderr.contains("done, 0/5 episodes"), "{stderr}");
    // Nothing written before was lost; the torn bytes are cut off on resume.
    assert!(lines(&log).starts_with(&before));
    let (code, _, stderr) = output(run_cmd("shortest-path", 2, &out));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains("1 already done"), "{stderr}");
    let now = lines(&log);
    assert_eq!(now.len(), 2);
    assert_eq!(now[0], before[0]);
}

/// A one-variant suite file running `agent` (JSON) over the smoke episodes, 100 steps.
fn suite_file(dir: &Path, agent: serde_json::Value) -> PathBuf {
    let suite = dir.join("suite.json");
    let json = serde_json::json!({
        "format": "ieve-bench-suite/1",
        "name": "cli-test",
        "description": "One variant.",
        "default_episodes": SMOKE,
        "env": { "max_steps": 100 },
        "variants": [{ "name": "v", "label": "V", "agent": agent }]
    });
    std::fs::write(&suite, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    suite
}

fn bench_cmd(suite: &Path, limit: usize, out: &Path) -> Command {
    let mut cmd = ieve();
    cmd.args(["bench", "run", "--threads", "1", "--limit"])
        .arg(limit.to_string())
        .arg("--suite")
        .arg(suite)
        .arg("--out")
        .arg(out);
    cmd
}

#[test]
fn bench_run_stops_at_the_first_failed_write() {
    let dir = tmp_dir("bench-failed-write");
    let suite = suite_file(&dir, serde_json::json!({ "kind": "shortest-path" }));
    let out = dir.join("out");
    let log = out.join("v/episodes.jsonl");
    let (code, _, stderr) = output(bench_cmd(&suite, 4, &out));
    assert_eq!(code, Some(0), "{stderr}");
    // "Interrupted" after the first record; then the disk fills up.
    let first = lines(&log)[0].clone();
    std::fs::write(&log, format!("{first}\n")).unwrap();
    let mut cmd = bench_cmd(&suite, 4, &out);
    with_file_size_limit(&mut cmd, first.len() as u64 + 10);
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("error: {}: File too large", log.display())),
        "{stderr}"
    );
    assert!(
        !stderr.contains("2/3") && !stderr.contains("3/3"),
        "episodes ran after the failed write: {stderr}"
    );
    assert_eq!(lines(&log)[0], first);
}

#[test]
fn bench_run_fails_a_variant_whose_every_episode_failed() {
    let dir = tmp_dir("bench-all-failed");
    let models = dir.join("no-models");
    std::fs::create_dir_all(&models).unwrap();
    let suite = suite_file(
        &dir,
        serde_json::json!({ "kind": "mod-iin", "config": { "matcher": { "kind": "xfeat-lighterglue" } } }),
    );
    let out = dir.join("out");
    let mut cmd = bench_cmd(&suite, 2, &out);
    cmd.env("IEVE_MODELS_DIR", &models);
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("variant v: all 2 episodes failed"),
        "{stderr}"
    );
    // Everything was written first.
    assert!(out.join("report.md").exists());
    assert_eq!(lines(&out.join("v/episodes.jsonl")).len(), 2);
}

#[test]
fn bench_run_refuses_an_invalid_matcher_setting_at_plan_time() {
    let dir = tmp_dir("bench-input-scale");
    let suite = suite_file(
        &dir,
        serde_json::json!({ "kind": "mod-iin", "config": { "matcher": { "input_scale": -1.0 } } }),
    );
    let out = dir.join("out");
    let (code, _, stderr) = output(bench_cmd(&suite, 1, &out));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("variants[0] (v).agent: config: matcher.input_scale = -1"),
        "{stderr}"
    );
    assert!(!out.exists(), "refused before the run folder was made");
}

#[test]
fn bench_run_refuses_too_many_threads() {
    let dir = tmp_dir("threads");
    let mut cmd = ieve();
    cmd.args(["bench", "run", "--suite", "smoke", "--threads", "100000"])
        .arg("--out")
        .arg(dir.join("out"));
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("--threads 100000: must be between 1 and 1024"),
        "{stderr}"
    );
}

/// The smoke scenes copied to `dir/scenes`, with `smoke-000.glb` corrupt.
fn scenes_with_a_broken_house(dir: &Path) -> PathBuf {
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    for entry in std::fs::read_dir(repo().join("scenes/smoke")).unwrap() {
        let p = entry.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, scenes.join(p.file_name().unwrap())).unwrap();
        }
    }
    std::fs::write(scenes.join("smoke-000.glb"), b"not a glb").unwrap();
    scenes
}

#[test]
fn run_retries_errored_episodes_and_fails_when_every_episode_failed() {
    let dir = tmp_dir("retry");
    let scenes = scenes_with_a_broken_house(&dir);
    // One episode (the first of the sorted list) is smoke-000's: it fails.
    let out = dir.join("out");
    let mut cmd = run_cmd("shortest-path", 1, &out);
    cmd.arg("--scenes").arg(&scenes);
    let (code, stdout, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stdout}{stderr}");
    assert!(stderr.contains("all 1 episodes failed"), "{stderr}");
    assert!(stdout.contains("\"success\": 0.0"), "{stdout}");
    assert!(!stdout.contains("-0.0"), "{stdout}");
    // The house repaired, the errored episodes run again and their new records win.
    std::fs::copy(
        repo().join("scenes/smoke/smoke-000.glb"),
        scenes.join("smoke-000.glb"),
    )
    .unwrap();
    let mut cmd = run_cmd("shortest-path", 1, &out);
    cmd.arg("--scenes").arg(&scenes);
    let (code, stdout, stderr) = output(cmd);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains("0 already done"), "{stderr}");
    assert!(stdout.contains("\"success\": 1.0"), "{stdout}");
    assert!(stdout.contains("\"errors\": 0"), "{stdout}");
}

#[test]
fn run_refuses_an_episodes_log_that_is_not_a_regular_file() {
    let dir = tmp_dir("dev-full");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink("/dev/full", out.join("episodes.jsonl")).unwrap();
    let (code, _, stderr) = output(run_cmd("shortest-path", 1, &out));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("episodes.jsonl: not a regular file"),
        "{stderr}"
    );
}

#[test]
fn run_stops_at_a_corrupt_line_naming_file_and_line() {
    let dir = tmp_dir("corrupt-line");
    let out = dir.join("out");
    let log = out.join("episodes.jsonl");
    let (code, _, stderr) = output(run_cmd("shortest-path", 2, &out));
    assert_eq!(code, Some(0), "{stderr}");
    let l = lines(&log);
    let corrupt = format!("{}\n{{\"garbage\n{}\n", l[0], l[1]);
    std::fs::write(&log, &corrupt).unwrap();
    let (code, _, stderr) = output(run_cmd("shortest-path", 2, &out));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("{}: line 2", log.display())),
        "{stderr}"
    );
    // Nothing was run over it or cut from it.
    assert_eq!(std::fs::read_to_string(&log).unwrap(), corrupt);
}

#[test]
fn render_to_a_full_stdout_is_an_error_not_a_panic() {
    let dir = tmp_dir("stdout-full");
    let mut cmd = ieve();
    cmd.args(["render", "--scene", "scenes/smoke/smoke-000.glb", "--out"])
        .arg(dir.join("out"))
        .stdout(std::fs::File::create("/dev/full").unwrap());
    let out = cmd.stderr(Stdio::piped()).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("error: writing to stdout: "), "{stderr}");
}

#[test]
fn match_refuses_images_under_the_minimum_size() {
    let dir = tmp_dir("tiny-image");
    let tiny = dir.join("tiny.png");
    image::RgbImage::new(4, 4).save(&tiny).unwrap();
    let mut cmd = ieve();
    cmd.arg("match")
        .arg(&tiny)
        .arg("agent/tests/fixtures/matching/a.png");
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("{}: 4×4 pixels, smaller than", tiny.display()))
            && stderr.contains("minimum of 64"),
        "{stderr}"
    );
}

/// CRC-32 (PNG's, ISO-HDLC) of `bytes`.
fn crc32(bytes: &[u8]) -> u32 {
    !bytes.iter().fold(!0u32, |mut c, &b| {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 == 1 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        c
    })
}

#[test]
fn match_refuses_a_png_declaring_a_huge_size_before_decoding_it() {
    let dir = tmp_dir("huge-image");
    let huge = dir.join("huge.png");
    let mut bytes = Vec::new();
    image::RgbImage::new(64, 64)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    // IHDR: 8-byte signature, length, "IHDR", width, height, …, CRC over type + data.
    bytes[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    bytes[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let crc = crc32(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(&huge, &bytes).unwrap();
    let mut cmd = ieve();
    cmd.arg("match")
        .arg(&huge)
        .arg("agent/tests/fixtures/matching/a.png");
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "{}: 100000×100000 pixels, larger than",
            huge.display()
        )),
        "{stderr}"
    );
}

#[test]
fn run_refuses_a_config_that_is_not_an_object() {
    let dir = tmp_dir("array-config");
    let config = dir.join("config.json");
    std::fs::write(&config, "[]").unwrap();
    for agent in ["ieve", "mod-iin"] {
        let mut cmd = run_cmd(agent, 1, &dir.join("out"));
        cmd.arg("--config").arg(&config);
        let (code, _, stderr) = output(cmd);
        assert_eq!(code, Some(1), "{agent}: {stderr}");
        assert!(
            stderr.contains(&format!("{}: not a JSON object", config.display())),
            "{agent}: {stderr}"
        );
    }
}

#[test]
fn run_names_a_missing_scenes_folder() {
    let dir = tmp_dir("no-scenes");
    let mut cmd = run_cmd("shortest-path", 1, &dir.join("out"));
    cmd.arg("--scenes").arg(dir.join("nowhere"));
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "--scenes {}: no such folder",
            dir.join("nowhere").display()
        )),
        "{stderr}"
    );
}

#[test]
fn io_errors_print_their_cause_once() {
    let dir = tmp_dir("io-cause");
    let mut cmd = run_cmd("ieve", 1, &dir.join("out"));
    cmd.arg("--config").arg(dir.join("missing.json"));
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert_eq!(
        stderr.matches("No such file or directory").count(),
        1,
        "{stderr}"
    );
}

// Issue 39: two writers, one folder; numeric fields without bounds.

/// A suite file `name` like [`suite_file`]'s, with `max_steps`.
fn suite_file_with(dir: &Path, name: &str, agent: serde_json::Value, max_steps: u32) -> PathBuf {
    let suite = dir.join(name);
    let json = serde_json::json!({
        "format": "ieve-bench-suite/1",
        "name": "cli-test",
        "description": "One variant.",
        "default_episodes": SMOKE,
        "env": { "max_steps": max_steps },
        "variants": [{ "name": "v", "label": "V", "agent": agent }]
    });
    std::fs::write(&suite, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    suite
}

/// Issue 39, defect 1: two `ieve bench run … --out F` started together with different suites
/// (one with `env.max_steps` 5) both exited 0, and `episodes.jsonl` held the records of both
/// plans. Now one of the two is always refused (by the folder's lock while the other runs, or
/// by its plan after), and every record in the folder is of the plan that stayed.
#[test]
fn issue39_two_runs_started_together_on_one_folder_never_mix() {
    let dir = tmp_dir("two-writers");
    let agent = serde_json::json!({ "kind": "shortest-path" });
    let suites = [
        suite_file_with(&dir, "long.json", agent.clone(), 100),
        suite_file_with(&dir, "short.json", agent, 5),
    ];
    let out = dir.join("out");
    let mut locked = 0;
    for round in 0..3 {
        let _ = std::fs::remove_dir_all(&out);
        // Alternate which one starts first.
        let order = if round % 2 == 0 { [0, 1] } else { [1, 0] };
        let children: Vec<_> = order
            .iter()
            .map(|&i| {
                let mut cmd = bench_cmd(&suites[i], 6, &out);
                cmd.stdout(Stdio::null()).stderr(Stdio::piped());
                cmd.spawn().unwrap()
            })
            .collect();
        let ends: Vec<(Option<i32>, String)> = children
            .into_iter()
            .map(|c| {
                let o = c.wait_with_output().unwrap();
                (
                    o.status.code(),
                    String::from_utf8_lossy(&o.stderr).into_owned(),
                )
            })
            .collect();
        let ok: Vec<&(Option<i32>, String)> = ends.iter().filter(|e| e.0 == Some(0)).collect();
        assert_eq!(ok.len(), 1, "exactly one of the two runs: {ends:?}");
        let refused = ends.iter().find(|e| e.0 != Some(0)).unwrap();
        assert_eq!(refused.0, Some(1), "{}", refused.1);
        let by_lock = refused.1.contains("run.lock: held by pid")
            && refused.1.contains("on host")
            && refused
                .1
                .contains("one process at a time writes this folder");
        let by_plan = refused.1.contains("holds another run (suite differs)");
        assert!(by_lock || by_plan, "{}", refused.1);
        locked += by_lock as usize;
        // The folder holds one plan's records, each once.
        let plan: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
        let max_steps = plan["suite"]["env"]["max_steps"].as_u64().unwrap();
        let records: Vec<serde_json::Value> = lines(&out.join("v/episodes.jsonl"))
            .iter()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(records.len(), 6, "each episode once");
        let prints: std::collections::BTreeSet<&str> = records
            .iter()
            .map(|r| r["fingerprint"].as_str().unwrap())
            .collect();
        assert_eq!(prints.len(), 1, "records of two plans: {prints:?}");
        assert!(
            records
                .iter()
                .all(|r| r["steps"].as_u64().unwrap() <= max_steps),
            "a record longer than the plan's {max_steps} steps"
        );
        assert!(!out.join("run.lock").exists(), "the lock went with its run");
    }
    // At least one round raced (the runs take seconds; starting one takes milliseconds).
    assert!(locked > 0, "no round was refused by the lock");
}

/// Issue 39, defect 2: `ieve match … --input-scale 100` aborted on a 36 GB allocation (exit
/// 134), and the same in an agent config killed `run` with no record. Refused naming the flag
/// or the field, before anything is loaded.
#[test]
fn issue39_matcher_input_scale_is_bounded() {
    let dir = tmp_dir("input-scale");
    let fixtures = repo().join("agent/tests/fixtures/matching");
    let mut cmd = ieve();
    cmd.arg("match")
        .arg(fixtures.join("a.png"))
        .arg(fixtures.join("b.png"))
        .args(["--input-scale", "100"]);
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("--input-scale: input_scale = 100: must be > 0 and at most 4"),
        "{stderr}"
    );
    let mut cmd = ieve();
    cmd.args([
        "reid",
        "evaluate",
        "--matcher",
        "xfeat-lighterglue",
        "--input-scale",
        "100",
    ])
    .arg("--data")
    .arg(dir.join("no-data"));
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("--input-scale: input_scale = 100"),
        "{stderr}"
    );
    // In a suite: refused when the suite is read, before the run folder exists. A scale within
    // the field's bound that makes the camera's view too large an input is refused too.
    for (scale, want) in [
        (
            100.0,
            "matcher.input_scale = 100: must be > 0 and at most 4",
        ),
        (4.0, "(the camera's view)"),
    ] {
        let suite = suite_file(
            &dir,
            serde_json::json!({ "kind": "ieve", "config": { "matcher": { "input_scale": scale } } }),
        );
        let out = dir.join("out");
        let (code, _, stderr) = output(bench_cmd(&suite, 1, &out));
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains("variants[0] (v).agent") && stderr.contains(want),
            "{stderr}"
        );
        assert!(!out.exists());
    }
}

/// Issue 39, defect 3: `matcher.threads` 1,000,000 hung while memory grew (300 started 4,196
/// OS threads); the CLI's `--threads` was capped, the field was not.
#[test]
fn issue39_matcher_threads_are_bounded() {
    let dir = tmp_dir("matcher-threads");
    let suite = suite_file(
        &dir,
        serde_json::json!({ "kind": "mod-iin", "config": { "matcher": { "threads": 1_000_000 } } }),
    );
    let out = dir.join("out");
    let (code, _, stderr) = output(bench_cmd(&suite, 1, &out));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("matcher.threads = 1000000: must be between 1 and 64"),
        "{stderr}"
    );
    assert!(!out.exists());
    let mut cmd = ieve();
    cmd.args([
        "reid",
        "evaluate",
        "--matcher",
        "disk-lightglue",
        "--matcher-threads",
        "300",
    ])
    .arg("--data")
    .arg(dir.join("no-data"));
    let (code, _, stderr) = output(cmd);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("--matcher-threads: threads = 300: must be between 1 and 64"),
        "{stderr}"
    );
}

/// Issue 39, defect 7: `ieve render --yaw NaN` wrote an all-black frame (depth 5.0
/// everywhere) and exited 0, while `--position NaN` was refused.
#[test]
fn issue39_render_refuses_a_nan_yaw() {
    let dir = tmp_dir("render-nan");
    for (flag, value) in [("--yaw", "NaN"), ("--pitch", "inf"), ("--yaw", "1e39")] {
        let mut cmd = ieve();
        cmd.args([
            "render",
            "--scene",
            "scenes/smoke/smoke-000.glb",
            flag,
            value,
        ])
        .arg("--out")
        .arg(dir.join("out"));
        let (code, _, stderr) = output(cmd);
        assert_eq!(code, Some(2), "{flag} {value}: {stderr}");
        assert!(
            stderr.contains(flag) && stderr.contains("expected a finite number of degrees"),
            "{stderr}"
        );
        assert!(!dir.join("out").exists(), "nothing written");
    }
}
