//! The campaign file, its cases and where each stands.

use segforce_run::{CHECKPOINT_FILE, LOCK_FILE, LOG_FILE};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The list of a campaign's cases in its directory: names and parameters, for `collect`.
pub const CASES_FILE: &str = "cases.json";

/// Locked by the `segforce campaign run` that works in a campaign directory.
pub const CAMPAIGN_LOCK_FILE: &str = "campaign.lock";

/// Refuses to make `dir` a campaign directory where it already holds something that is not
/// a campaign's (no `cases.json` of segforce's beside it): nothing of the user's is written
/// over.
pub fn check_campaign_dir(dir: &Path) -> Result<(), CampaignError> {
    let foreign = |reason: &str| CampaignError::File {
        path: dir.to_path_buf(),
        reason: format!("{reason}: choose another directory (-o)"),
    };
    let mut entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(_) if dir.exists() && !dir.is_dir() => return Err(foreign("not a directory")),
        Err(source) => {
            return Err(CampaignError::Io {
                path: dir.to_path_buf(),
                source,
            })
        }
    };
    if entries.next().is_none() {
        return Ok(());
    }
    if !dir.join(CASES_FILE).exists() {
        return Err(foreign(
            "not empty and not a campaign directory (it has no cases.json)",
        ));
    }
    read_cases(dir)
        .map(|_| ())
        .map_err(|_| foreign("its cases.json is not a segforce campaign's"))
}

/// The most cases a campaign holds (and values a range gives).
pub const MAX_CASES: usize = 100_000;

/// A campaign that cannot run: the file, or the case, the key and the reason.
#[derive(Debug, Error)]
pub enum CampaignError {
    #[error("{path}: {reason}")]
    File { path: PathBuf, reason: String },
    #[error("case `{case}`: {reason}")]
    Case { case: String, reason: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Analysis(#[from] segforce_analysis::AnalysisError),
    #[error(transparent)]
    Write(#[from] segforce_samplers::SamplerError),
    /// A process, a signal handler: the system refused, not a file.
    #[error("{what}: {source}")]
    System {
        what: &'static str,
        source: std::io::Error,
    },
    /// Slurm's options, its script or `sbatch` (the message says which).
    #[error("{0}")]
    Slurm(String),
    #[error(transparent)]
    Run(#[from] segforce_run::RunError),
}

/// What the file says besides its `version`: one base scenario and its keys to vary, or
/// `[[part]]`s of them (a study across flow geometries in one campaign).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCampaign {
    version: u32,
    #[serde(default)]
    part: Vec<RawPart>,
}

/// A base scenario and its keys to vary.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPart {
    /// A part's name, which begins its cases' names.
    name: Option<String>,
    base: Option<PathBuf>,
    scenario: Option<toml::Table>,
    replicas: Option<u32>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    vary: toml::Table,
    #[serde(default)]
    zip: toml::Table,
}

/// One case: its name (its parameters), the parameters and its scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    pub name: String,
    /// The `[[part]]` it comes from, where the campaign file names its parts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub part: Option<String>,
    /// `(key, value)` in the campaign file's order, `seed` last where there are replicas;
    /// values as TOML writes them.
    pub parameters: Vec<(String, String)>,
    /// The base scenario with the parameters set.
    #[serde(skip)]
    pub scenario: String,
}

/// A campaign: its cases, each checked.
#[derive(Debug)]
pub struct Campaign {
    pub cases: Vec<Case>,
}

/// Where a case stands, from its run directory and the campaign's record of its last run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseState {
    /// No run directory yet.
    Pending,
    /// A segforce process holds its run directory's lock now.
    Running,
    /// Its last run ended in an error ([`Case::failure`] says which).
    Failed,
    /// A checkpoint and no summary: stopped part-way, `--resume` continues it.
    Resumable,
    Done,
}

impl CaseState {
    /// Whether a campaign still has this case to run (a running case is someone's already).
    pub fn unfinished(self) -> bool {
        matches!(
            self,
            CaseState::Pending | CaseState::Failed | CaseState::Resumable
        )
    }
}

/// The folder of a campaign directory that holds each case's scenario, the standard error of
/// its runs and the exit status of its last.
pub const CASE_FILES: &str = "scenarios";

impl Case {
    pub fn dir(&self, campaign_dir: &Path) -> PathBuf {
        campaign_dir.join(&self.name)
    }

    /// `scenarios/<case>.<extension>` in the campaign directory.
    pub fn file(&self, campaign_dir: &Path, extension: &str) -> PathBuf {
        campaign_dir
            .join(CASE_FILES)
            .join(format!("{}.{extension}", self.name))
    }

    pub fn state(&self, campaign_dir: &Path) -> CaseState {
        let dir = self.dir(campaign_dir);
        if segforce_analysis::RunDir::new(&dir).is_finished() {
            CaseState::Done
        } else if is_locked(&dir.join(LOCK_FILE)) {
            CaseState::Running
        } else if self.failure(campaign_dir).is_some() {
            CaseState::Failed
        } else if dir.join(CHECKPOINT_FILE).exists() {
            CaseState::Resumable
        } else {
            CaseState::Pending
        }
    }

    /// How the case's last run failed: its exit status and the last line of its log (or of
    /// its standard error); `None` if it did not, or has not run.
    pub fn failure(&self, campaign_dir: &Path) -> Option<String> {
        let status = std::fs::read_to_string(self.file(campaign_dir, "exit")).ok()?;
        let status = status.trim();
        if status == "0" || status == "3" {
            return None;
        }
        let lines = |path: PathBuf| std::fs::read_to_string(path).unwrap_or_default();
        let stderr = lines(self.file(campaign_dir, "stderr"));
        let log = lines(self.dir(campaign_dir).join(LOG_FILE));
        // segforce's own one-line error first; else what the run logged last.
        let line = stderr
            .lines()
            .rev()
            .find(|l| l.starts_with("error:"))
            .or_else(|| {
                log.lines()
                    .chain(stderr.lines())
                    .rev()
                    .find(|l| !l.trim().is_empty() && !l.starts_with("progress:"))
            })
            .unwrap_or("");
        Some(format!("exit status {status}: {line}"))
    }
}

/// Whether another process holds the advisory lock of the file at `path` (a run's
/// `run.lock`); a missing file is not locked. Only a shared probe: it takes nothing a run
/// could be refused for, and lets go at once.
fn is_locked(path: &Path) -> bool {
    std::fs::File::open(path).is_ok_and(|file| {
        matches!(
            file.try_lock_shared(),
            Err(std::fs::TryLockError::WouldBlock)
        )
    })
}

impl Campaign {
    /// Reads the campaign file at `path` and expands and checks every case: one bad case
    /// refuses the campaign, naming the case, the key and the reason.
    pub fn load(path: &Path) -> Result<Campaign, CampaignError> {
        let file = |reason: String| CampaignError::File {
            path: path.to_path_buf(),
            reason,
        };
        let text = segforce_scenario::read_input(path).map_err(|source| CampaignError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let one_line = |e: toml::de::Error| file(e.message().trim().replace('\n', " "));
        let mut table: toml::Table = toml::from_str(&text).map_err(one_line)?;
        // `version` and `[[part]]` here; a single part's keys are the rest of the file.
        let mut head = toml::Table::new();
        for key in ["version", "part"] {
            if let Some(value) = table.remove(key) {
                head.insert(key.into(), value);
            }
        }
        let raw: RawCampaign = head.try_into().map_err(one_line)?;
        if raw.version != 1 {
            return Err(file(format!(
                "version = {}: this segforce reads campaign files of version 1",
                raw.version
            )));
        }
        let parts = match (table.is_empty(), raw.part.is_empty()) {
            (_, true) => vec![table.try_into::<RawPart>().map_err(one_line)?],
            (true, false) => raw.part,
            (false, false) => {
                return Err(file(
                    "with [[part]]s, each part has its base and keys; nothing else but \
                     `version` at the top"
                        .into(),
                ))
            }
        };
        let mut cases = Vec::new();
        for part in &parts {
            if cases.len() > MAX_CASES {
                return Err(file(format!(
                    "its parts make more than {MAX_CASES} cases, the most a campaign holds"
                )));
            }
            if parts.len() > 1 && part.name.is_none() {
                return Err(file(
                    "every [[part]] needs a `name`, which begins its cases' names".into(),
                ));
            }
            if let Some(problem) = part.name.as_deref().and_then(folder_name_problem) {
                return Err(file(format!("[[part]] name: {problem}")));
            }
            cases.extend(expand(path, part).map_err(|e| match (e, &part.name) {
                (CampaignError::File { path, reason }, Some(name)) => CampaignError::File {
                    path,
                    reason: format!("part `{name}`: {reason}"),
                },
                (e, _) => e,
            })?);
        }
        if cases.len() > MAX_CASES {
            return Err(file(format!(
                "its parts make {} cases; a campaign holds at most {MAX_CASES}",
                cases.len()
            )));
        }
        let mut names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
        names.sort_unstable();
        if let Some(pair) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(file(format!(
                "two cases are both named `{}`: a value is listed twice",
                pair[0]
            )));
        }
        Ok(Campaign { cases })
    }

    /// Writes the list of cases into the campaign directory (atomically).
    pub fn write_cases(&self, dir: &Path) -> Result<(), CampaignError> {
        std::fs::create_dir_all(dir).map_err(|source| CampaignError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let text = serde_json::to_string_pretty(&self.cases).expect("cases serialize");
        segforce_samplers::write_atomically(&dir.join(CASES_FILE), text.as_bytes())?;
        Ok(())
    }
}

/// The cases of the campaign in `dir`, from its `cases.json` (their scenarios are in
/// `scenarios/`).
pub fn read_cases(dir: &Path) -> Result<Vec<Case>, CampaignError> {
    let path = dir.join(CASES_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| CampaignError::Io {
        path: path.clone(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| CampaignError::File {
        path,
        reason: format!("not a campaign's list of cases: {e}"),
    })
}

/// The values of one key: a list, a range `{ from, to, step }` (both ends included, within a
/// millionth of a step), or a single value.
fn values(key: &str, value: &toml::Value) -> Result<Vec<toml::Value>, String> {
    match value {
        toml::Value::Array(list) if !list.is_empty() => Ok(list.clone()),
        toml::Value::Array(_) => Err(format!("`{key}`: an empty list of values")),
        toml::Value::Table(range) => {
            let number = |name: &str| {
                range.get(name).and_then(number).ok_or_else(|| {
                    format!("`{key}`: a range is {{ from = A, to = B, step = S }}, numbers")
                })
            };
            let (from, to, step) = (number("from")?, number("to")?, number("step")?);
            if range.len() != 3
                || step.is_nan()
                || step <= 0.0
                || to < from
                || !from.is_finite()
                || !to.is_finite()
            {
                return Err(format!(
                    "`{key}`: a range runs from `from` up to `to` in steps `step` > 0"
                ));
            }
            let count = ((to - from) / step + 1e-6).floor() as usize + 1;
            if count > MAX_CASES {
                return Err(format!("`{key}`: {count} values; at most {MAX_CASES}"));
            }
            Ok((0..count)
                .map(|i| toml::Value::Float(from + i as f64 * step))
                .collect())
        }
        single => Ok(vec![single.clone()]),
    }
}

/// The first two of `combinations` that are one run though written differently (`30` and
/// `30.0`, `0.0` and `-0.0`): equal value by value, numbers as numbers.
fn same_run_twice(combinations: &[Vec<&toml::Value>]) -> Option<(usize, usize)> {
    let key = |values: &Vec<&toml::Value>| -> Vec<String> {
        values
            .iter()
            .map(|v| match number(v) {
                Some(x) => format!("{}", x + 0.0),
                None => v.to_string(),
            })
            .collect()
    };
    let mut keyed: Vec<(Vec<String>, usize)> = combinations
        .iter()
        .enumerate()
        .map(|(k, values)| (key(values), k))
        .collect();
    keyed.sort();
    keyed
        .windows(2)
        .find(|w| w[0].0 == w[1].0)
        .map(|w| (w[0].1.min(w[1].1), w[0].1.max(w[1].1)))
}

/// A row of values as `(a, b)`.
fn show(values: &[&toml::Value]) -> String {
    let shown: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    format!("({})", shown.join(", "))
}

/// A value as a number, if it is one.
fn number(value: &toml::Value) -> Option<f64> {
    value
        .as_float()
        .or_else(|| value.as_integer().map(|i| i as f64))
}

/// Why `name` cannot be a case's folder in a campaign directory, if it cannot: its other
/// entries' names, `.` and `..`, an empty name, a `/` or a control character (a newline
/// would split a Slurm array's list of cases), more than 200 bytes.
pub fn folder_name_problem(name: &str) -> Option<String> {
    // `figures`: where `plot` and `validate` draw a campaign's figures.
    let reserved = [
        CASES_FILE,
        CASE_FILES,
        CAMPAIGN_LOCK_FILE,
        crate::slurm::SLURM_FILES,
        "figures",
    ];
    if name.is_empty() || name == "." || name == ".." {
        Some(format!("`{name}` is not a folder name"))
    } else if reserved.contains(&name)
        || name
            .strip_prefix(crate::collect::COLLECTED)
            .is_some_and(|rest| rest.is_empty() || rest.starts_with('.'))
    {
        Some(format!(
            "`{name}` is a name the campaign directory uses for its own files"
        ))
    } else if name.contains('/') || name.chars().any(char::is_control) {
        Some(format!(
            "{name:?} holds a `/` or a control character, which a folder name cannot"
        ))
    } else if name.len() > 200 {
        Some("more than 200 bytes, too long for a folder name".into())
    } else {
        None
    }
}

/// The cases of one part of a campaign file at `path`.
fn expand(path: &Path, part: &RawPart) -> Result<Vec<Case>, CampaignError> {
    let file = |reason: String| CampaignError::File {
        path: path.to_path_buf(),
        reason,
    };
    // One key in two of set, vary and zip: which value a case runs would be a guess.
    let tables = [("set", &part.set), ("vary", &part.vary), ("zip", &part.zip)];
    for (i, (a, first)) in tables.iter().enumerate() {
        for (b, second) in &tables[i + 1..] {
            if let Some(key) = first.keys().find(|k| second.contains_key(*k)) {
                return Err(file(format!(
                    "`{}` is in both [{a}] and [{b}]: give each key in one of them",
                    segforce_scenario::shortened(key)
                )));
            }
        }
    }
    let base = match (&part.base, &part.scenario) {
        (Some(base), None) => {
            let base = path.parent().unwrap_or(Path::new(".")).join(base);
            segforce_scenario::read_input(&base)
                .map_err(|e| file(format!("base = {}: {e}", base.display())))?
        }
        (None, Some(table)) => toml::to_string(table).expect("a TOML table writes"),
        _ => {
            return Err(file(
                "give the base scenario either as `base = \"FILE\"` or as a [scenario] table, \
                     not both or neither"
                    .into(),
            ))
        }
    };
    // `[set]`: keys every case shares, changed from the base file's.
    let mut base = base;
    for (key, value) in &part.set {
        base = segforce_scenario::with_override(&base, key, &value.to_string())
            .map_err(|e| file(format!("[set] {key}: {e}")))?;
    }
    // The base file's own lines where nothing was set in it.
    let parse = if part.set.is_empty() {
        segforce_scenario::parse
    } else {
        segforce_scenario::parse_generated
    };
    let base_seed = parse(&base)
        .map_err(|e| file(format!("the base scenario: {e}")))?
        .seed;
    let mut axes: Vec<Vec<Vec<(String, toml::Value)>>> = Vec::new();
    for (key, value) in &part.vary {
        let values = values(key, value).map_err(file)?;
        let each: Vec<Vec<&toml::Value>> = values.iter().map(|v| vec![v]).collect();
        if let Some((a, b)) = same_run_twice(&each) {
            return Err(file(format!(
                "`{key}`: {} and {} are the same value, listed twice",
                values[a], values[b]
            )));
        }
        axes.push(values.into_iter().map(|v| vec![(key.clone(), v)]).collect());
    }
    if !part.zip.is_empty() {
        let lists: Vec<(String, Vec<toml::Value>)> = part
            .zip
            .iter()
            .map(|(key, value)| values(key, value).map(|v| (key.clone(), v)))
            .collect::<Result<_, _>>()
            .map_err(file)?;
        let length = lists[0].1.len();
        if let Some((key, list)) = lists.iter().find(|(_, list)| list.len() != length) {
            return Err(file(format!(
                "[zip] lists advance together and must be as long: `{}` has {length}, `{key}` {}",
                lists[0].0,
                list.len()
            )));
        }
        let rows: Vec<Vec<&toml::Value>> = (0..length)
            .map(|i| lists.iter().map(|(_, l)| &l[i]).collect())
            .collect();
        if let Some((a, b)) = same_run_twice(&rows) {
            return Err(file(format!(
                "[zip] entries {} and {} {} and {} are the same case, listed twice",
                a + 1,
                b + 1,
                show(&rows[a]),
                show(&rows[b])
            )));
        }
        axes.push(
            (0..length)
                .map(|i| {
                    lists
                        .iter()
                        .map(|(k, l)| (k.clone(), l[i].clone()))
                        .collect()
                })
                .collect(),
        );
    }
    let replicas = part.replicas.map_or(1, u64::from);
    if replicas == 0 {
        return Err(file("replicas = 0: at least one".into()));
    }
    // Counted before a case is made: a product of long lists must not be built to be refused.
    let count = axes
        .iter()
        .fold(replicas as f64, |count, axis| count * axis.len() as f64);
    if count > MAX_CASES as f64 {
        return Err(file(format!(
            "`vary`, `zip` and `replicas` make {count:.3e} cases; a campaign holds at most \
             {MAX_CASES}"
        )));
    }
    if part.replicas.is_some() {
        axes.push(
            (0..replicas)
                .map(|r| {
                    vec![(
                        "seed".to_string(),
                        toml::Value::Integer((base_seed + r) as i64),
                    )]
                })
                .collect(),
        );
    }
    let mut combinations: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
    for axis in &axes {
        combinations = combinations
            .iter()
            .flat_map(|done| {
                axis.iter().map(move |next| {
                    let mut all = done.clone();
                    all.extend(next.iter().cloned());
                    all
                })
            })
            .collect();
    }
    combinations
        .into_iter()
        .map(|parameters| case(&base, part.name.as_deref(), parameters))
        .collect::<Result<Vec<_>, _>>()
}

fn case(
    base: &str,
    part: Option<&str>,
    parameters: Vec<(String, toml::Value)>,
) -> Result<Case, CampaignError> {
    let short = |key: &str| key.rsplit('.').next().unwrap_or(key).to_string();
    let shown: Vec<(String, String)> = parameters
        .iter()
        .map(|(k, v)| (k.clone(), v.to_string().trim_matches('"').to_string()))
        .collect();
    let name = shown
        .iter()
        .map(|(k, v)| format!("{}={v}", short(k)))
        .collect::<Vec<_>>()
        .join("_");
    let name = match (part, name.is_empty()) {
        (Some(part), true) => part.to_string(),
        (Some(part), false) => format!("{part}_{name}"),
        (None, true) => "base".to_string(),
        (None, false) => name,
    };
    let refuse = |reason: String| CampaignError::Case {
        case: name.clone(),
        reason,
    };
    if let Some(problem) = folder_name_problem(&name) {
        return Err(refuse(format!(
            "its name (its part and parameters) is not a usable folder name: {problem}"
        )));
    }
    let mut scenario = base.to_string();
    for (key, value) in &parameters {
        scenario = segforce_scenario::with_override(&scenario, key, &value.to_string())
            .map_err(|e| refuse(e.to_string()))?;
    }
    let resolved =
        segforce_scenario::parse_generated(&scenario).map_err(|e| refuse(e.to_string()))?;
    // The step's limit is known from the scenario: refused here, before any case runs.
    segforce_run::setup::check_time_step(&resolved).map_err(|e| refuse(e.to_string()))?;
    Ok(Case {
        name,
        part: part.map(str::to_string),
        parameters: shown,
        scenario,
    })
}
