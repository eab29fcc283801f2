//! The corpus of bad inputs and abuses in `tests/bad_inputs/` (see its README): every case
//! exits with status 2 and one line naming what is wrong, without a panic, within seconds,
//! and leaves its folder as it found it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use serde::Deserialize;

/// A small valid scenario (a second of CPU to finish).
const BASE: &str = "version = 1\nseed = 7\n[domain]\nlength = 10\nwidth = 8\ndepth = 16\n\
    [flow]\nnormalized_curvature = 2\ngravity = 9.81\n\
    [time]\nsettling = 0.25\nshear_ramp = 0.01\ntransient = 0.03\naveraging = 0.05\n\
    [sampling]\nprofile_interval = 0.005\nsnapshot_interval = 0.05\n";

/// A refusal takes well under this; a case still running then hangs or simulates, and is
/// killed.
const TIME_LIMIT: Duration = Duration::from_secs(20);

#[derive(Deserialize)]
struct Cases {
    case: Vec<Case>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    args: Vec<String>,
    expect: Vec<String>,
    #[serde(default)]
    setup: Vec<Setup>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Setup {
    action: String,
    path: String,
    #[serde(default)]
    at: usize,
    #[serde(default)]
    text: String,
    #[serde(default)]
    from: String,
    #[serde(default)]
    to: String,
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs")
}

fn segforce(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_segforce"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("segforce runs")
}

/// `segforce args` in `dir`, killed once it has run [`TIME_LIMIT`]: its status (None when
/// killed) and its stderr.
fn segforce_within_limit(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_segforce"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("segforce runs");
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if started.elapsed() > TIME_LIMIT {
            child.kill().unwrap();
            child.wait().unwrap();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    (status, err)
}

/// A finished and a stopped run of [`BASE`], made once per test binary.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("base.toml"), BASE).unwrap();
        let out = segforce(dir.path(), &["run", "base.toml", "-o", "finished"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let out = segforce(
            dir.path(),
            &["run", "base.toml", "-o", "stopped", "--stop-at-step", "200"],
        );
        assert_eq!(out.status.code(), Some(3));
        dir
    })
    .path()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// A fresh working folder for `case`: the scenario, the user's folder and file, and the
/// fixture runs it names.
fn workspace(case: &Case) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("base.toml"), BASE).unwrap();
    std::fs::write(dir.path().join("file.txt"), "a file of the user's\n").unwrap();
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("summary.json"), "my own notes\n").unwrap();
    std::fs::write(mine.join("notes.txt"), "more notes\n").unwrap();
    let words = case.args.iter().chain(case.setup.iter().map(|s| &s.path));
    let named: Vec<&String> = words.collect();
    for run in ["finished", "stopped"] {
        if named.iter().any(|w| w.starts_with(run)) {
            copy_dir(&fixtures().join(run), &dir.path().join(run));
        }
    }
    for s in &case.setup {
        let path = dir.path().join(&s.path);
        match s.action.as_str() {
            "flip" => {
                let mut bytes = std::fs::read(&path).unwrap();
                bytes[s.at] ^= 0x10;
                std::fs::write(&path, bytes).unwrap();
            }
            "truncate" => {
                let bytes = std::fs::read(&path).unwrap();
                std::fs::write(&path, &bytes[..s.at]).unwrap();
            }
            "lines" => {
                let text = std::fs::read_to_string(&path).unwrap();
                let kept: String = text.split_inclusive('\n').take(s.at).collect();
                std::fs::write(&path, kept).unwrap();
            }
            "write" => std::fs::write(&path, &s.text).unwrap(),
            "replace" => {
                let text = std::fs::read_to_string(&path).unwrap();
                assert!(
                    text.contains(&s.from),
                    "{}: `{}` is not in {}",
                    case.name,
                    s.from,
                    s.path
                );
                std::fs::write(&path, text.replacen(&s.from, &s.to, 1)).unwrap();
            }
            "remove" => std::fs::remove_file(&path).unwrap(),
            other => panic!("{}: unknown setup action `{other}`", case.name),
        }
    }
    dir
}

/// Every file under `dir` with its contents, and every folder (as None).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut found = BTreeMap::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(folder) = pending.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            let relative = path.strip_prefix(dir).unwrap().to_path_buf();
            if path.is_dir() {
                found.insert(relative, None);
                pending.push(path);
            } else {
                found.insert(relative, Some(std::fs::read(&path).unwrap()));
            }
        }
    }
    found
}

/// What is wrong with the outcome of `args` in `dir`, if anything.
fn check(dir: &Path, args: &[&str], expect: &[String]) -> Option<String> {
    let before = tree(dir);
    let (status, err) = segforce_within_limit(dir, args);
    let line = err.trim();
    let mut problems = Vec::new();
    match status {
        Some(2) => {}
        None => problems.push(format!("still running after {TIME_LIMIT:?}")),
        Some(code) => problems.push(format!("exit status {code}, not 2")),
    }
    if err.contains("panicked") {
        problems.push("panicked".into());
    }
    if line.lines().count() != 1 || !line.starts_with("error: ") {
        problems.push("not one line starting with `error: `".into());
    }
    for word in expect {
        if !line.contains(word.as_str()) {
            problems.push(format!("lacks `{word}`"));
        }
    }
    let after = tree(dir);
    if after != before {
        let changed: Vec<String> = before
            .keys()
            .chain(after.keys())
            .filter(|k| before.get(*k) != after.get(*k))
            .map(|k| k.display().to_string())
            .collect();
        problems.push(format!("changed or left behind: {}", changed.join(", ")));
    }
    (!problems.is_empty()).then(|| format!("{}: {line}", problems.join("; ")))
}

#[test]
fn every_bad_scenario_is_refused_before_anything_runs() {
    let mut failures = Vec::new();
    let mut count = 0;
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus().join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for file in files {
        let bytes = std::fs::read(&file).unwrap();
        let header = String::from_utf8_lossy(bytes.split(|&b| b == b'\n').next().unwrap());
        let expect: Vec<String> = header
            .strip_prefix("# expect: ")
            .unwrap_or_else(|| panic!("{}: no `# expect:` line", file.display()))
            .split(" | ")
            .map(str::to_string)
            .collect();
        let dir = tempfile::tempdir().unwrap();
        let path = file.to_str().unwrap();
        if let Some(problem) = check(dir.path(), &["run", path, "-o", "out"], &expect) {
            failures.push(format!("{}: {problem}", file.display()));
        }
        count += 1;
    }
    assert!(count >= 90, "only {count} scenario files");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_bad_invocation_is_refused_and_loses_nothing() {
    let text = std::fs::read_to_string(corpus().join("cli.toml")).unwrap();
    let cases: Cases = toml::from_str(&text).unwrap();
    assert!(cases.case.len() >= 100, "only {} cases", cases.case.len());
    let mut failures = Vec::new();
    for case in &cases.case {
        let dir = workspace(case);
        let args: Vec<&str> = case.args.iter().map(String::as_str).collect();
        if let Some(problem) = check(dir.path(), &args, &case.expect) {
            failures.push(format!("{}: {problem}", case.name));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
