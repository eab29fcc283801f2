//! `segforce run`: a killed run resumes from its checkpoint to the same result, bad
//! scenarios are refused before anything runs, and `--quick` runs end to end.

use std::path::Path;
use std::process::{Command, Output};

fn segforce(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_segforce"))
        .args(args)
        .output()
        .expect("segforce runs")
}

/// A short controlled-velocity run with gravity (seconds of CPU).
const SCENARIO: &str = "version = 1\nseed = 7\n[domain]\nlength = 10\nwidth = 8\ndepth = 16\n\
    [flow]\nnormalized_curvature = 2\ngravity = 9.81\n\
    [time]\nsettling = 0.25\nshear_ramp = 0.01\ntransient = 0.03\naveraging = 0.05\n\
    [sampling]\nprofile_interval = 0.005\nsnapshot_interval = 0.05\n";

/// `segforce run SCENARIO -o DIR` in the background, returned once its log holds `marker`.
fn spawn_until(scenario: &Path, dir: &Path, marker: &str) -> std::process::Child {
    let child = Command::new(env!("CARGO_BIN_EXE_segforce"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "-o",
            dir.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let log = dir.join("log.txt");
    let started = std::time::Instant::now();
    while !std::fs::read_to_string(&log).is_ok_and(|l| l.contains(marker)) {
        assert!(
            started.elapsed().as_secs() < 120,
            "the run's log never said `{marker}`"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child
}

/// Sends SIGTERM to `child` and returns its exit status.
fn terminate(mut child: std::process::Child) -> Option<i32> {
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    child.wait().unwrap().code()
}

/// Runs segforce with `args` and checks its exit status, showing its stderr otherwise.
fn exits_with(args: &[&str], code: i32) -> Output {
    let out = segforce(args);
    assert_eq!(
        out.status.code(),
        Some(code),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Resumes the stopped run in `parts` to its end and checks that its tables, summary and
/// resolved scenario are those of `whole`, a run that never stopped.
fn resume_to_the_same_result(parts: &Path, whole: &Path) {
    exits_with(&["run", "--resume", parts.to_str().unwrap()], 0);
    same_result(parts, whole);
}

/// The tables, summary and resolved scenario of the run in `parts` are those of `whole`.
fn same_result(parts: &Path, whole: &Path) {
    for file in [
        "intruder.csv",
        "global.csv",
        "profiles_raw.csv",
        "profiles.csv",
        "summary.json",
        "scenario.resolved.toml",
    ] {
        assert_eq!(
            read(&whole.join(file)),
            read(&parts.join(file)),
            "{file} differs after resuming"
        );
    }
}

#[test]
fn a_stopped_run_resumes_to_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let whole = dir.path().join("whole");
    let parts = dir.path().join("parts");
    let out = exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            whole.to_str().unwrap(),
            "--threads",
            "2",
        ],
        0,
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("F_seg"));
    // Stopped twice: in settling and in the averaging window.
    for stop in ["3000", "30000"] {
        let args: Vec<&str> = if stop == "3000" {
            vec![
                "run",
                scenario.to_str().unwrap(),
                "-o",
                parts.to_str().unwrap(),
                "--threads",
                "2",
                "--stop-at-step",
                stop,
            ]
        } else {
            vec![
                "run",
                "--resume",
                parts.to_str().unwrap(),
                "--threads",
                "1",
                "--stop-at-step",
                stop,
            ]
        };
        let out = segforce(&args);
        assert_eq!(
            out.status.code(),
            Some(3),
            "a stopped run exits with 3: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("--resume"),
            "stop message names the way on"
        );
    }
    resume_to_the_same_result(&parts, &whole);
    assert!(whole.join("snapshots/particles_000000.vtp").exists());
    assert!(whole.join("snapshots/particles.pvd").exists());
    // A second run into the same directory is refused rather than overwriting it.
    let out = segforce(&[
        "run",
        scenario.to_str().unwrap(),
        "-o",
        whole.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already holds a run"));
}

/// SIGTERM (what Slurm sends at a time limit, and `scancel`) mid-run writes a checkpoint and
/// exits with 3; the resumed run ends with the tables and summary of a run that never
/// stopped. A resume under an edited scenario is refused.
#[test]
fn a_run_stopped_by_sigterm_resumes_to_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    let run = |args: &[&str]| segforce(args);
    let out = run(&[
        "run",
        scenario.to_str().unwrap(),
        "-o",
        whole.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Once the shear has started (the log says so), signal it.
    let child = spawn_until(&scenario, &parts, "shear starts");
    assert_eq!(
        terminate(child),
        Some(3),
        "a run stopped by SIGTERM exits with 3"
    );
    let log = parts.join("log.txt");
    assert!(read(&log).contains("stopped at step"), "{}", read(&log));
    assert!(
        !parts.join("summary.json").exists(),
        "it stopped before its end"
    );

    // The resolved scenario edited: the resume is refused, nothing written.
    let resolved = parts.join("scenario.resolved.toml");
    let original = read(&resolved);
    std::fs::write(&resolved, original.replace("seed = 7", "seed = 8")).unwrap();
    let out = run(&["run", "--resume", parts.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("was changed after the run started"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(&resolved, original).unwrap();

    let out = run(&["run", "--resume", parts.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in ["intruder.csv", "global.csv", "profiles.csv", "summary.json"] {
        assert_eq!(
            read(&whole.join(file)),
            read(&parts.join(file)),
            "{file} differs after a SIGTERM and a resume"
        );
    }
}

/// A run directory belongs to one run: while a run writes it, a resume into it is refused
/// naming the process, and so is a new run; `-o` into a folder of the user's own that is
/// not empty is refused and leaves its files alone; `--max-wall-time` stops a run cleanly
/// with exit status 3, and `--resume` finishes it.
#[test]
fn a_run_directory_belongs_to_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let busy = dir.path().join("busy");
    let child = spawn_until(&scenario, &busy, "tangential scheme");
    let out = segforce(&["run", "--resume", busy.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("in use by another segforce run") && err.contains(&child.id().to_string()),
        "{err}"
    );
    let out = segforce(&[
        "run",
        scenario.to_str().unwrap(),
        "-o",
        busy.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("already holds a run"));
    assert_eq!(terminate(child), Some(3));

    // A run still building or writing its first checkpoint holds the lock before the
    // checkpoint exists: a resume names it as in use, not as holding no checkpoint.
    let starting = dir.path().join("starting");
    std::fs::create_dir(&starting).unwrap();
    let lock = std::fs::File::create(starting.join("run.lock")).unwrap();
    lock.try_lock().unwrap();
    let out = segforce(&["run", "--resume", starting.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("in use by another segforce run"), "{err}");
    drop(lock);

    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("summary.json"), "my own notes").unwrap();
    let out = segforce(&[
        "run",
        scenario.to_str().unwrap(),
        "-o",
        mine.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("not empty and not a segforce run"), "{err}");
    assert_eq!(read(&mine.join("summary.json")), "my own notes");
    assert_eq!(
        std::fs::read_dir(&mine).unwrap().count(),
        1,
        "nothing added"
    );

    let timed = dir.path().join("timed");
    exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            timed.to_str().unwrap(),
            "--max-wall-time",
            "0.5",
        ],
        3,
    );
    assert!(read(&timed.join("log.txt")).contains("at its wall-time limit"));
    exits_with(&["run", "--resume", timed.to_str().unwrap()], 0);
    assert!(timed.join("summary.json").exists());
}

#[test]
fn bad_scenarios_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    for (text, words) in [
        (
            "version = 1\n[flow]\noverburden_pressure = -5\n",
            vec!["flow.overburden_pressure", "-5", "positive"],
        ),
        (
            "version = 1\n[flow]\ntype = \"chute\"\noverburden_pressure = 1000\n",
            vec!["flow.overburden_pressure", "free surface"],
        ),
        (
            "version = 1\n[intruder]\nsize_ratio = 6\n[domain]\nwidth = 8\n",
            vec!["domain.width", "too thin"],
        ),
        (
            "version = 1\n[time]\ntime_step = 1e-4\n",
            vec!["time step", "exceeds the limit", "Rayleigh"],
        ),
        (
            "version = 1\n[time]\nsettling = 0.1\n",
            vec!["time.settling = 0.1 s", "too short", "needs at least"],
        ),
    ] {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let run = dir.path().join("run");
        let out = segforce(&["run", path.to_str().unwrap(), "-o", run.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        for w in words {
            assert!(err.contains(w), "{text}: `{err}` lacks `{w}`");
        }
        assert!(!run.exists(), "nothing may be written for {text}");
    }
}

/// More threads than cores only slow the passes: a request beyond the cores is capped, with
/// a note (here on the benchmark, which reports the threads it used).
#[test]
fn thread_requests_beyond_the_cores_are_capped() {
    let out = segforce(&[
        "bench",
        "--threads",
        "1000",
        "--particles",
        "100",
        "--prepare-steps",
        "10",
        "--warmup-steps",
        "1",
        "--steps",
        "1",
        "--json",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("1000 threads asked for"), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    assert_eq!(report["threads"], cores);
}

/// `bench --tile-cache FILE` reuses a tile it wrote and never writes over anything else.
#[test]
fn the_tile_cache_never_overwrites_a_file_it_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let mine = dir.path().join("notes.toml");
    std::fs::write(&mine, "my scenario").unwrap();
    let out = segforce(&[
        "bench",
        "--tile-cache",
        mine.to_str().unwrap(),
        "--steps",
        "1",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("is not a benchmark tile"), "{err}");
    assert_eq!(read(&mine), "my scenario");
}

/// Without a terminal, the run's log gets progress lines (simulated time, steps/s, ETA).
#[test]
fn progress_goes_to_the_log_without_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let run = dir.path().join("run");
    exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            run.to_str().unwrap(),
            "--log-progress",
            "0.2",
        ],
        0,
    );
    let log = read(&run.join("log.txt"));
    let line = log
        .lines()
        .find(|l| l.starts_with("progress:"))
        .expect(&log);
    assert!(line.contains("steps/s") && line.contains("ETA"), "{line}");
}

/// `[intruder] count = 2`: two intruders, each tethered at mid-depth at its own x–y site
/// (the lattice's 2 × 1 in a 16 d × 8 d box, 6 d apart surface to surface), sampled each,
/// summarized each and pooled; a run stopped and resumed gives the same tables.
#[test]
fn several_intruders_are_placed_sampled_and_summarized_each() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("two.toml");
    std::fs::write(
        &scenario,
        SCENARIO.replace("length = 10", "length = 16") + "[intruder]\ncount = 2\n",
    )
    .unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    let scenario = scenario.to_str().unwrap();
    let out = exits_with(&["run", scenario, "-o", whole.to_str().unwrap()], 0);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("intruder 1") && stdout.contains("pooled"),
        "{stdout}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&read(&whole.join("run_info.json"))).unwrap();
    let intruders = info["intruders"].as_array().unwrap();
    assert_eq!(intruders.len(), 2);
    assert_ne!(intruders[0]["id"], intruders[1]["id"]);
    assert_eq!(
        intruders[0]["tether"]["anchor"],
        intruders[1]["tether"]["anchor"]
    );
    let table = read(&whole.join("intruder.csv"));
    let numbers: Vec<&str> = table.lines().skip(1).map(|l| &l[..2]).collect();
    assert!(
        numbers.chunks(2).all(|pair| pair == ["0,", "1,"]),
        "rows alternate by intruder"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&read(&whole.join("summary.json"))).unwrap();
    let each = summary["intruders"].as_array().unwrap();
    assert_eq!(each.len(), 2);
    for (k, entry) in each.iter().enumerate() {
        assert_eq!(entry["intruder"], k);
        assert!(entry["segregation_force"]["value"].is_f64());
        assert!(entry["local"]["pressure"].is_f64());
    }
    assert_eq!(summary["pooled"][0]["intruders"], serde_json::json!([0, 1]));
    // Stopped in the transient and resumed: the same tables.
    exits_with(
        &[
            "run",
            scenario,
            "-o",
            parts.to_str().unwrap(),
            "--stop-at-step",
            "27000",
        ],
        3,
    );
    resume_to_the_same_result(&parts, &whole);
}

/// `time.target_error`: the window grows by a tenth of `averaging` at a time and ends at the
/// first check whose F_seg error meets the target. A fixed 0.15 s window of the same run is
/// the reference: its tables, cut at that check, are the target run's, and the errors of its
/// prefixes say which check meets a target taken from them.
#[test]
fn a_run_to_a_target_error_stops_when_its_error_first_meets_it() {
    use segforce_analysis::{mean_estimate, Recorder, RunDir};
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: String| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let fixed = write(
        "fixed.toml",
        SCENARIO.replace("averaging = 0.05", "averaging = 0.15"),
    );
    let long = dir.path().join("long");
    exits_with(
        &["run", fixed.to_str().unwrap(), "-o", long.to_str().unwrap()],
        0,
    );
    let reference = RunDir::new(&long);
    let info = reference.read_run_info().unwrap();
    let samples = Recorder::read_raw(&reference).unwrap().intruder;
    let window: Vec<_> = samples
        .iter()
        .filter(|s| s.time >= info.steady_start)
        .collect();
    // The checks: after 0.05 s, then every 0.005 s (500 steps, 50 samples) up to 0.15 s.
    let error_after = |samples: usize| {
        let series: Vec<f64> = window[..samples]
            .iter()
            .map(|s| s.segregation_force)
            .collect();
        let e = mean_estimate(&series, info.intruder_interval).unwrap();
        e.stderr.max(e.block_stderr)
    };
    let checks: Vec<usize> = (0..=20).map(|c| 501 + 50 * c).collect();
    let errors: Vec<f64> = checks.iter().map(|&n| error_after(n)).collect();
    // A target first met at a check after the second one, whatever the trajectory: the
    // first later error below both of the first two.
    let floor = errors[0].min(errors[1]);
    let met = 2 + errors[2..]
        .iter()
        .position(|&e| e < floor)
        .expect("the error falls below its first two checks' within the window");
    let target = errors[met];
    let first = errors.iter().position(|&e| e <= target).unwrap();
    assert_eq!(first, met);
    eprintln!("errors at the checks {errors:?}: target {target:.4e} N first met at check {first}");
    let to_target = write(
        "target.toml",
        SCENARIO.replace(
            "averaging = 0.05",
            &format!("averaging = 0.05\ntarget_error = {target:e}\nmax_averaging = 0.15"),
        ),
    );
    let short = dir.path().join("short");
    exits_with(
        &[
            "run",
            to_target.to_str().unwrap(),
            "-o",
            short.to_str().unwrap(),
        ],
        0,
    );
    let summary: serde_json::Value =
        serde_json::from_str(&read(&short.join("summary.json"))).unwrap();
    let outcome = &summary["window"]["target"];
    assert_eq!(outcome["met"], true, "{outcome}");
    let averaging = outcome["averaging"].as_f64().unwrap();
    assert!(
        (averaging - (0.05 + 0.005 * first as f64)).abs() < 1e-9,
        "{averaging} s"
    );
    // The run's error comes from its series in memory, this one from the table read back:
    // the same to rounding, not always to the bit.
    let error = outcome["error"].as_f64().unwrap();
    assert!(
        (error - errors[first]).abs() <= 1e-12 * errors[first],
        "{error} against {}",
        errors[first]
    );
    // The target run is the fixed run cut at that check.
    let cut = |path: &Path, rows: usize| -> Vec<String> {
        read(path).lines().take(rows).map(str::to_owned).collect()
    };
    let rows = read(&short.join("intruder.csv")).lines().count();
    assert_eq!(
        rows,
        samples.len() - window.len() + checks[first] + 1,
        "header and rows"
    );
    assert_eq!(
        cut(&short.join("intruder.csv"), rows),
        cut(&long.join("intruder.csv"), rows)
    );
    // Stopped after the first check and resumed: the window's series is read back from the
    // table, and the run ends at the same check. The first check is 0.05 s into the window,
    // the met one `first` checks of 500 steps (Δt = 1e-5 s) later: stopped half-way.
    let first_check = ((info.steady_start + 0.05) / 1e-5).round() as u64;
    let stop = (first_check + 250 * first as u64).to_string();
    let parts = dir.path().join("parts");
    exits_with(
        &[
            "run",
            to_target.to_str().unwrap(),
            "-o",
            parts.to_str().unwrap(),
            "--stop-at-step",
            &stop,
        ],
        3,
    );
    resume_to_the_same_result(&parts, &short);
    // Never met: the longest window, said so.
    let never = write(
        "never.toml",
        SCENARIO.replace(
            "averaging = 0.05",
            "averaging = 0.05\ntarget_error = 1e-12\nmax_averaging = 0.06",
        ),
    );
    let capped = dir.path().join("capped");
    exits_with(
        &[
            "run",
            never.to_str().unwrap(),
            "-o",
            capped.to_str().unwrap(),
        ],
        0,
    );
    let summary: serde_json::Value =
        serde_json::from_str(&read(&capped.join("summary.json"))).unwrap();
    assert_eq!(summary["window"]["target"]["met"], false);
    assert!((summary["window"]["target"]["averaging"].as_f64().unwrap() - 0.06).abs() < 1e-9);
    assert!(read(&capped.join("log.txt")).contains("has not met, at the longest window"));
}

/// `bench --run RUN_DIR` times the engine's step and the run's own loop from a stopped run's
/// checkpoint, on a scratch copy: the run directory is left byte for byte as it was, and a
/// checkpoint too near the run's end is refused with the numbers.
#[test]
fn bench_times_a_stopped_runs_loop_without_touching_it() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let stopped = dir.path().join("stopped");
    exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            stopped.to_str().unwrap(),
            "--stop-at-step",
            "27000",
        ],
        3,
    );
    let snapshot = |root: &Path| -> Vec<(String, Vec<u8>)> {
        let mut files: Vec<_> = std::fs::read_dir(root)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
            .collect();
        files.sort();
        files
    };
    let before = snapshot(&stopped);
    let out = exits_with(
        &[
            "bench",
            "--run",
            stopped.to_str().unwrap(),
            "--steps",
            "1000",
            "--warmup-steps",
            "200",
            "--json",
        ],
        0,
    );
    let timing: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(timing["from_step"], 27000);
    for key in [
        "engine_particle_steps_per_second",
        "production_particle_steps_per_second",
    ] {
        assert!(timing[key].as_f64().unwrap() > 0.0, "{key}: {timing}");
    }
    assert_eq!(snapshot(&stopped), before, "the run directory is only read");
    let out = segforce(&[
        "bench",
        "--run",
        stopped.to_str().unwrap(),
        "--steps",
        "10000",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("at step 27000, 6000 steps from the run's end"),
        "{stderr}"
    );
}

/// `bench --run RUN_DIR --export-liggghts DIR` hands a stopped run's state to LIGGGHTS 3.8
/// (installed by scripts/test), which steps it to the run's end: its tethers start from the
/// very forces segforce recorded at that step (same intruders, anchors and stiffness), and
/// the lid, held at P₀ by aveforce as segforce's by its force law, moves as segforce's does
/// to within 0.2 d over the 6,000 steps. That bound catches a load that is missing or
/// reversed (the lid would leave the bed), not a subtle one: just after the hand-over the
/// bed is still compacting, and LIGGGHTS's contacts restart without their tangential
/// history, so its lid sinks 0.07 d further here; validation/liggghts compares the two over
/// a steady window. A state still settling is refused, and so is a folder holding a file
/// segforce did not write.
#[test]
fn a_stopped_run_steps_on_in_liggghts_from_the_same_state() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let run = dir.path().join("run");
    let start = 28000;
    exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            run.to_str().unwrap(),
            "--stop-at-step",
            &start.to_string(),
        ],
        3,
    );
    // A bed still settling under its drag has no flow LIGGGHTS could continue.
    let settling = dir.path().join("settling");
    exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            settling.to_str().unwrap(),
            "--stop-at-step",
            "1000",
        ],
        3,
    );
    let refused = segforce(&[
        "bench",
        "--run",
        settling.to_str().unwrap(),
        "--export-liggghts",
        dir.path().join("early").to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("still settling"));
    assert!(!dir.path().join("early").exists());
    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("in.segforce"), "my own deck\n").unwrap();
    let refused = segforce(&[
        "bench",
        "--run",
        run.to_str().unwrap(),
        "--export-liggghts",
        foreign.to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("was not written by segforce"));
    assert_eq!(read(&foreign.join("in.segforce")), "my own deck\n");

    let deck = dir.path().join("liggghts");
    exits_with(
        &[
            "bench",
            "--run",
            run.to_str().unwrap(),
            "--export-liggghts",
            deck.to_str().unwrap(),
        ],
        0,
    );
    let export: serde_json::Value = serde_json::from_str(&read(&deck.join("export.json"))).unwrap();
    let export = &export["export"];
    assert_eq!(export["start_step"], start);
    let steps = export["steps"].as_u64().unwrap();
    let out = Command::new("liggghts")
        .args(["-in", "in.segforce", "-log", "log.liggghts"])
        .current_dir(&deck)
        .output()
        .expect("LIGGGHTS 3.8 must be installed: apt-get install liggghts (scripts/test does it)");
    assert!(
        out.status.success(),
        "liggghts failed: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    exits_with(&["run", "--resume", run.to_str().unwrap()], 0);

    // LIGGGHTS's series: step, each tether's force along z, the lid's mean particle height.
    let series: Vec<Vec<f64>> = read(&deck.join("series.txt"))
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let at = |step: u64| {
        series
            .iter()
            .find(|r| r[0] as u64 == step)
            .unwrap_or_else(|| panic!("series.txt has no row at step {step}"))
    };
    let intruders = export["intruders"].as_array().unwrap();
    assert!(!intruders.is_empty());
    let table = read(&run.join("intruder.csv"));
    for (k, intruder) in intruders.iter().enumerate() {
        let number = intruder["intruder"].as_u64().unwrap().to_string();
        let segforce_force: f64 = table
            .lines()
            .map(|l| l.split(',').collect::<Vec<_>>())
            .find(|c| c[0] == number && c[2] == start.to_string())
            .expect("segforce's sample at the start step")[4]
            .parse()
            .unwrap();
        let liggghts_force = at(start)[1 + k];
        assert!(
            (liggghts_force - segforce_force).abs() <= 1e-6 * segforce_force.abs().max(1e-3),
            "intruder {number}: LIGGGHTS's spring {liggghts_force} N, segforce's {segforce_force} N"
        );
    }
    // The lid's rise over the steps, from segforce's global table and LIGGGHTS's series.
    let global = read(&run.join("global.csv"));
    let lid_at = |step: u64| -> f64 {
        global
            .lines()
            .map(|l| l.split(',').collect::<Vec<_>>())
            .find(|c| c[1] == step.to_string())
            .unwrap_or_else(|| panic!("global.csv has no row at step {step}"))[5]
            .parse()
            .unwrap()
    };
    let end = start + steps;
    let last = |r: &Vec<f64>| r[r.len() - 1];
    let d = export["diameter"].as_f64().unwrap();
    let segforce_rise = lid_at(end) - lid_at(start);
    let liggghts_rise = last(at(end)) - last(at(start));
    // The bed is still compacting: a lid that never moved in LIGGGHTS would be no lid.
    assert!(
        segforce_rise < -0.05 * d && liggghts_rise < -0.05 * d,
        "the lid moved {segforce_rise} m in segforce, {liggghts_rise} m in LIGGGHTS: both should sink"
    );
    assert!(
        (segforce_rise - liggghts_rise).abs() < 0.2 * d,
        "the lid moved {segforce_rise} m in segforce, {liggghts_rise} m in LIGGGHTS"
    );
}

/// The raw tables are appended, and a checkpoint records their lengths: rows a run wrote
/// after its last checkpoint (it was killed before the next) are cut off on resume and
/// written again, the same; a table cut shorter than the checkpoint recorded is refused.
#[test]
fn a_resume_cuts_the_tables_back_to_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let scenario = scenario.to_str().unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    exits_with(&["run", scenario, "-o", whole.to_str().unwrap()], 0);
    let parts_arg = parts.to_str().unwrap();
    exits_with(
        &["run", scenario, "-o", parts_arg, "--stop-at-step", "27000"],
        3,
    );
    let table = parts.join("intruder.csv");
    let recorded = std::fs::read(&table).unwrap();
    let mut longer = recorded.clone();
    longer.extend_from_slice(b"0,9.9e-1,1e-2,0e0,0e0,0e0,0e0,0e0\n");
    std::fs::write(&table, &longer).unwrap();
    resume_to_the_same_result(&parts, &whole);

    let cut = dir.path().join("cut");
    let cut_arg = cut.to_str().unwrap();
    exits_with(
        &["run", scenario, "-o", cut_arg, "--stop-at-step", "27000"],
        3,
    );
    let table = cut.join("global.csv");
    let text = std::fs::read(&table).unwrap();
    std::fs::write(&table, &text[..text.len() / 2]).unwrap();
    let out = exits_with(&["run", "--resume", cut_arg], 2);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("global.csv") && stderr.contains("where the checkpoint recorded"),
        "{stderr}"
    );
}

/// The samples a run holds are appended to its tables whenever they pass a bound (1 MiB),
/// between checkpoints too, so that its memory does not grow with its wall time. Here fine
/// profiles (200 bins every 1e-3 s) pass it in the transient, before the append at the
/// window's start; the run is killed (no checkpoint since its start) and resumed to the same
/// tables.
#[test]
fn samples_past_the_memory_bound_are_appended_between_checkpoints() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    // A transient of 0.1 s: the first append (about 0.03 s after the shear starts) comes seconds of wall
    // time before the window's own.
    let fine = SCENARIO
        .replace(
            "profile_interval = 0.005",
            "profile_interval = 0.001\nbin_width = 0.1",
        )
        .replace("transient = 0.03", "transient = 0.1");
    std::fs::write(&scenario, fine).unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            whole.to_str().unwrap(),
        ],
        0,
    );
    let mut child = spawn_until(&scenario, &parts, "shear starts");
    let table = parts.join("profiles_raw.csv");
    let started = std::time::Instant::now();
    while !table.exists() {
        assert!(started.elapsed().as_secs() < 120, "no table was appended");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let log = read(&parts.join("log.txt"));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !log.contains("held from here"),
        "the table was appended in the transient, before the window's own append: {log}"
    );
    resume_to_the_same_result(&parts, &whole);
}

/// `segforce run` under a file-size limit of `kib` KiB (bash's `ulimit -f`, standing in
/// for a full disk or a quota).
fn run_with_file_limit(kib: u64, args: &[&str]) -> Output {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    Command::new("bash")
        .args([
            "-c",
            &format!(
                "ulimit -f {kib}; exec '{}' {}",
                env!("CARGO_BIN_EXE_segforce"),
                quoted.join(" ")
            ),
        ])
        .output()
        .expect("bash runs")
}

/// The temporary files (`.NAME.PID.tmp`) in `dir`.
fn temporary_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with('.') && name.ends_with(".tmp"))
        .collect()
}

/// Out of disk space (a file-size limit here): a run that cannot write its first checkpoint
/// stops with exit 2 naming it, leaves no temporary file, and the next `run -o` into the
/// same directory starts afresh (it held no result); one that cannot write a later one
/// stops the same way keeping its last good checkpoint, from which it resumes to the
/// result of a run that was never stopped.
#[test]
fn a_run_out_of_disk_stops_naming_the_file_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let scenario = scenario.to_str().unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    let parts_arg = parts.to_str().unwrap();

    let first = run_with_file_limit(16, &["run", scenario, "-o", parts_arg]);
    let stderr = String::from_utf8_lossy(&first.stderr);
    assert_eq!(first.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("checkpoint.bin") && stderr.contains("File too large"),
        "{stderr}"
    );
    assert!(temporary_files(&parts).is_empty());
    assert!(!parts.join("checkpoint.bin").exists());

    // Started afresh in the same directory, stopped part-way, then out of space again.
    exits_with(
        &["run", scenario, "-o", parts_arg, "--stop-at-step", "27000"],
        3,
    );
    let checkpoint = std::fs::read(parts.join("checkpoint.bin")).unwrap();
    // A limit the tables reach as they grow, or the next checkpoint at once.
    let largest = std::fs::read_dir(&parts)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name() != "checkpoint.bin")
        .map(|e| e.metadata().unwrap().len())
        .max()
        .unwrap();
    let later = run_with_file_limit(largest / 1024 + 1, &["run", "--resume", parts_arg]);
    let stderr = String::from_utf8_lossy(&later.stderr);
    assert_eq!(later.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("File too large"), "{stderr}");
    assert!(temporary_files(&parts).is_empty());
    let kept = std::fs::read(parts.join("checkpoint.bin")).unwrap();
    assert!(
        kept == checkpoint || !stderr.contains("checkpoint.bin"),
        "the checkpoint changed though writing it failed"
    );

    exits_with(&["run", scenario, "-o", whole.to_str().unwrap()], 0);
    resume_to_the_same_result(&parts, &whole);
}

/// A full filesystem, a real one: a 64 MiB tmpfs mounted in a mount namespace of the test's
/// own (`unshare`), the run stopped part-way there, the rest of the space filled. The resume
/// stops with exit 2 in one line naming the file it could not write, keeps its checkpoint
/// and leaves no temporary file; once space is freed it resumes to the result of a run that
/// never stopped.
#[test]
fn a_run_on_a_full_filesystem_stops_naming_the_file_and_resumes_once_freed() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let (fs, out) = (dir.path().join("fs"), dir.path().join("out"));
    std::fs::create_dir_all(&fs).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    let script = r#"
        mount -t tmpfs -o size=64m tmpfs "$FS" || exit 90
        "$BIN" run "$SCENARIO" -o "$FS/parts" --stop-at-step 27000 2>/dev/null; echo $? > "$OUT/stop.rc"
        cp "$FS/parts/checkpoint.bin" "$OUT/checkpoint.before"
        cat /dev/zero > "$FS/filler" 2>/dev/null
        "$BIN" run --resume "$FS/parts" 2> "$OUT/full.stderr"; echo $? > "$OUT/full.rc"
        cp "$FS/parts/checkpoint.bin" "$OUT/checkpoint.after"
        ls -A "$FS/parts" > "$OUT/listing"
        rm "$FS/filler"
        "$BIN" run --resume "$FS/parts" 2> "$OUT/resume.stderr"; echo $? > "$OUT/resume.rc"
        cp -r "$FS/parts" "$OUT/parts"
    "#;
    // As root a mount namespace alone; otherwise a user namespace maps the caller to root.
    let status = Command::new("unshare")
        .args(["--mount", "--map-root-user", "bash", "-c", script])
        .env("FS", &fs)
        .env("OUT", &out)
        .env("BIN", env!("CARGO_BIN_EXE_segforce"))
        .env("SCENARIO", &scenario)
        .status()
        .expect("unshare (util-linux) runs");
    assert_ne!(
        status.code(),
        Some(90),
        "this test needs a mount namespace (`unshare --mount --map-root-user`) to mount its \
         small tmpfs; this machine refused it"
    );
    assert!(status.success(), "the script failed: {status}");
    let text = |name: &str| read(&out.join(name)).trim().to_string();
    assert_eq!(text("stop.rc"), "3");
    let stderr = text("full.stderr");
    assert_eq!(text("full.rc"), "2", "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(
        errors[0].contains("No space left on device") && errors[0].contains("/parts/"),
        "the message names neither the cause nor the file: {stderr}"
    );
    assert_eq!(
        std::fs::read(out.join("checkpoint.before")).unwrap(),
        std::fs::read(out.join("checkpoint.after")).unwrap(),
        "the checkpoint changed though the filesystem was full"
    );
    let listing = text("listing");
    assert!(
        !listing.lines().any(|f| f.ends_with(".tmp")),
        "temporary files left on the full filesystem: {listing}"
    );
    assert_eq!(text("resume.rc"), "0", "{}", text("resume.stderr"));

    let whole = dir.path().join("whole");
    exits_with(
        &[
            "run",
            scenario.to_str().unwrap(),
            "-o",
            whole.to_str().unwrap(),
        ],
        0,
    );
    same_result(&out.join("parts"), &whole);
}
