//! The workspace's layering, checked: this test is the project's record of which crate
//! may depend on which.
//!
//! Crates are classified by where their manifest lies, relative to the workspace root,
//! so a new crate is classified as soon as it is a member:
//!
//! - `services/common/**/Cargo.toml`: a **common** crate (pure building blocks);
//! - `services/<stage>/Cargo.toml` and `services/<stage>/**/Cargo.toml`: a crate of the
//!   **stage** `<stage>` (so `services/sim/camera`, `sim-camera`, is part of `sim`);
//! - `ipc-types/Cargo.toml`: the frame types; `supervisor/Cargo.toml`: the supervisor;
//! - `lockstep/Cargo.toml` and the root `Cargo.toml`: **runners**, which may link stages.
//!
//! The rules ("depends" means a normal or a build dependency unless said otherwise):
//!
//! 1. No stage crate depends on a crate of another stage (a stage's own crates may
//!    depend on each other).
//! 2. A dev-dependency between two stages is allowed only if [`ALLOWED_DEV_EDGES`]
//!    lists it, with its reason; an entry no longer used is an error too, so the list
//!    stays true.
//! 3. The supervisor depends on no stage crate.
//! 4. No common crate (`services/common/*`) depends on a stage crate.
//! 5. `ipc-types` depends on nothing of the project.
//! 6. Only a stage's binary (`src/main.rs`, `src/bin/**`) names `iceoryx2` or the IPC
//!    runtime: no other line of a stage crate's `src/**/*.rs` (comment lines aside)
//!    holds the token `iceoryx2` (or an `iceoryx2_*` crate), a path `runtime::`, or a
//!    `use runtime;` / `runtime {`.
//!
//! The manifests are read with `cargo metadata --no-deps` (nothing is built); the rules
//! are a pure function over a small model of the workspace, which the second test feeds
//! planted violations.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The dev-dependencies allowed between stages: (from package, to package, reason).
const ALLOWED_DEV_EDGES: &[(&str, &str, &str)] = &[
    (
        "planner",
        "sim",
        "property tests plan in scenes the simulator builds",
    ),
    (
        "vision",
        "sim",
        "tests read rendered frames with the simulator's ground truth",
    ),
    (
        "team-client",
        "sim",
        "tests talk to the built-in game controller's team port",
    ),
];

/// Where a crate stands in the layering.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Group {
    /// A crate of the named stage.
    Stage(String),
    /// `services/common/*`.
    Common,
    /// `ipc-types`.
    IpcTypes,
    /// `supervisor`.
    Supervisor,
    /// `lockstep` and the root package.
    Runner,
    /// Anywhere else: no rule applies.
    Other,
}

/// The kind of a dependency, as `cargo metadata` tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Normal,
    Build,
    Dev,
}

impl Kind {
    fn label(self) -> &'static str {
        match self {
            Kind::Normal => "normal",
            Kind::Build => "build",
            Kind::Dev => "dev",
        }
    }
}

/// A workspace member and its dependencies on other workspace members.
#[derive(Debug, Clone)]
struct Crate {
    name: String,
    group: Group,
    deps: Vec<(String, Kind)>,
}

/// One source file of a crate.
#[derive(Debug, Clone)]
struct Source {
    /// The package it belongs to.
    krate: String,
    /// Its path inside the crate's directory, with `/`: `src/lib.rs`.
    file: String,
    /// The path to report, relative to the workspace root.
    shown: String,
    text: String,
}

const RULE_1: &str = "rule 1: no stage crate depends on another stage";
const RULE_2_UNLISTED: &str =
    "rule 2: a dev-dependency between stages must be in ALLOWED_DEV_EDGES";
const RULE_2_STALE: &str = "rule 2: ALLOWED_DEV_EDGES lists only edges in use";
const RULE_3: &str = "rule 3: the supervisor depends on no stage library";
const RULE_4: &str = "rule 4: services/common/* depends on no stage";
const RULE_5: &str = "rule 5: ipc-types depends on nothing of the project";
const RULE_6: &str = "rule 6: only a stage's binary names iceoryx2 or the runtime";

/// Classifies a crate by its manifest's path relative to the workspace root (`/`-separated).
fn classify(manifest: &str) -> Group {
    let parts: Vec<&str> = manifest.split('/').collect();
    match parts.as_slice() {
        ["Cargo.toml"] | ["lockstep", "Cargo.toml"] => Group::Runner,
        ["ipc-types", "Cargo.toml"] => Group::IpcTypes,
        ["supervisor", "Cargo.toml"] => Group::Supervisor,
        ["services", "common", .., "Cargo.toml"] => Group::Common,
        ["services", stage, _, ..] => Group::Stage((*stage).to_string()),
        _ => Group::Other,
    }
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Whether `line` holds `word` starting at an identifier boundary, with `after` true of
/// the text right after it.
fn has_word(line: &str, word: &str, after: impl Fn(&str) -> bool) -> bool {
    line.match_indices(word).any(|(at, _)| {
        let starts_word = line[..at]
            .chars()
            .next_back()
            .is_none_or(|c| !is_ident_char(c));
        starts_word && after(&line[at + word.len()..])
    })
}

/// Whether a (non-comment) line names iceoryx2 or the IPC runtime.
fn names_ipc(line: &str) -> bool {
    let iceoryx2 = has_word(line, "iceoryx2", |rest| {
        // `iceoryx2` itself or one of its `iceoryx2_*` crates, not `iceoryx2x`.
        !rest.starts_with(char::is_alphanumeric)
    });
    let runtime = has_word(line, "runtime", |rest| {
        rest.starts_with("::") || rest.starts_with(';') || rest.starts_with('{')
    });
    iceoryx2 || runtime
}

/// Whether a file (path inside its crate) is part of a stage's library rather than its binary.
fn is_library_source(file: &str) -> bool {
    file.starts_with("src/") && file != "src/main.rs" && !file.starts_with("src/bin/")
}

/// Every violation of the layering in the model, one line each.
fn check(crates: &[Crate], sources: &[Source], allowed: &[(&str, &str, &str)]) -> Vec<String> {
    let groups: HashMap<&str, &Group> =
        crates.iter().map(|c| (c.name.as_str(), &c.group)).collect();
    let mut out = Vec::new();
    let mut used = vec![false; allowed.len()];

    for krate in crates {
        let from = krate.name.as_str();
        for (to, kind) in &krate.deps {
            let Some(to_group) = groups.get(to.as_str()).copied() else {
                continue; // not a workspace member
            };
            let kind_label = kind.label();
            match (&krate.group, to_group) {
                (Group::Stage(s), Group::Stage(t)) if s != t => {
                    if *kind == Kind::Dev {
                        let entry = allowed.iter().position(|(f, d, _)| *f == from && d == to);
                        match entry {
                            Some(i) => used[i] = true,
                            None => out.push(format!(
                                "[{RULE_2_UNLISTED}] {from} (stage {s}) -> {to} (stage {t}) [dev]"
                            )),
                        }
                    } else {
                        out.push(format!(
                            "[{RULE_1}] {from} (stage {s}) -> {to} (stage {t}) [{kind_label}]"
                        ));
                    }
                }
                (Group::Supervisor, Group::Stage(t)) if *kind != Kind::Dev => out.push(format!(
                    "[{RULE_3}] {from} (supervisor) -> {to} (stage {t}) [{kind_label}]"
                )),
                (Group::Common, Group::Stage(t)) if *kind != Kind::Dev => out.push(format!(
                    "[{RULE_4}] {from} (common) -> {to} (stage {t}) [{kind_label}]"
                )),
                (Group::IpcTypes, _) if *kind != Kind::Dev => out.push(format!(
                    "[{RULE_5}] {from} (ipc-types) -> {to} (workspace member) [{kind_label}]"
                )),
                _ => {}
            }
        }
    }

    for ((from, to, reason), used) in allowed.iter().zip(used) {
        if !used {
            out.push(format!(
                "[{RULE_2_STALE}] ALLOWED_DEV_EDGES entry {from} -> {to} (\"{reason}\") is stale: \
                 no dev-dependency between these stages; remove it"
            ));
        }
    }

    for source in sources {
        let Some(Group::Stage(stage)) = groups.get(source.krate.as_str()).copied() else {
            continue;
        };
        if !is_library_source(&source.file) {
            continue;
        }
        for (index, line) in source.text.lines().enumerate() {
            let trimmed = line.trim();
            if trimmed.starts_with("//") || !names_ipc(line) {
                continue;
            }
            out.push(format!(
                "[{RULE_6}] {} (stage {stage}) {}:{}: {trimmed}",
                source.krate,
                source.shown,
                index + 1
            ));
        }
    }
    out
}

/// Runs `cargo metadata --no-deps` on the workspace.
fn metadata() -> serde_json::Value {
    let cargo = option_env!("CARGO")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("CARGO").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("cargo"));
    let output = Command::new(&cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--manifest-path",
        ])
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", cargo.display()));
    assert!(
        output.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("cargo metadata printed invalid JSON")
}

/// A path relative to `root`, `/`-separated.
fn relative(path: &Path, root: &Path) -> String {
    let rel = path.strip_prefix(root).unwrap_or(path);
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

/// Every `.rs` file under `dir`, sorted, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut paths: Vec<PathBuf> = entries
        .map(|e| e.expect("cannot read a directory entry").path())
        .collect();
    paths.sort();
    for path in paths {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The model of the real workspace: its members (sorted by name) and its stage crates' sources.
fn workspace_model() -> (Vec<Crate>, Vec<Source>) {
    let meta = metadata();
    let root = PathBuf::from(
        meta["workspace_root"]
            .as_str()
            .expect("cargo metadata has no workspace_root"),
    );
    let members: BTreeSet<&str> = meta["workspace_members"]
        .as_array()
        .expect("cargo metadata has no workspace_members")
        .iter()
        .filter_map(|id| id.as_str())
        .collect();
    let packages: Vec<&serde_json::Value> = meta["packages"]
        .as_array()
        .expect("cargo metadata has no packages")
        .iter()
        .filter(|p| p["id"].as_str().is_some_and(|id| members.contains(id)))
        .collect();

    // A member's directory -> its package name, to recognise path dependencies.
    let mut dirs: HashMap<PathBuf, String> = HashMap::new();
    let mut parsed = Vec::new();
    for package in &packages {
        let name = package["name"].as_str().expect("a package without a name");
        let manifest = PathBuf::from(
            package["manifest_path"]
                .as_str()
                .expect("a package without a manifest_path"),
        );
        let dir = manifest
            .parent()
            .expect("a manifest without a directory")
            .to_path_buf();
        dirs.insert(dir.clone(), name.to_string());
        parsed.push((
            name.to_string(),
            classify(&relative(&manifest, &root)),
            dir,
            *package,
        ));
    }

    let mut crates = Vec::new();
    let mut sources = Vec::new();
    for (name, group, dir, package) in parsed {
        let mut deps = BTreeSet::new();
        for dep in package["dependencies"].as_array().into_iter().flatten() {
            let Some(path) = dep["path"].as_str() else {
                continue; // from a registry or git: not a member
            };
            let Some(member) = dirs.get(Path::new(path)) else {
                continue;
            };
            let kind = match dep["kind"].as_str() {
                None => Kind::Normal,
                Some("build") => Kind::Build,
                Some("dev") => Kind::Dev,
                Some(other) => panic!("{name}: unknown dependency kind {other:?}"),
            };
            deps.insert((member.clone(), kind));
        }
        if matches!(group, Group::Stage(_)) {
            let mut files = Vec::new();
            rust_files(&dir.join("src"), &mut files);
            for file in files {
                let text = std::fs::read_to_string(&file)
                    .unwrap_or_else(|e| panic!("cannot read {}: {e}", file.display()));
                sources.push(Source {
                    krate: name.clone(),
                    file: relative(&file, &dir),
                    shown: relative(&file, &root),
                    text,
                });
            }
        }
        crates.push(Crate {
            name,
            group,
            deps: deps.into_iter().collect(),
        });
    }
    crates.sort_by(|a, b| a.name.cmp(&b.name));
    (crates, sources)
}

#[test]
fn the_workspace_keeps_its_layering() {
    let (crates, sources) = workspace_model();
    let stages = crates
        .iter()
        .filter(|c| matches!(c.group, Group::Stage(_)))
        .count();
    assert!(stages >= 8, "only {stages} stage crates found: {crates:#?}");
    let unplaced: Vec<&str> = crates
        .iter()
        .filter(|c| c.group == Group::Other)
        .map(|c| c.name.as_str())
        .collect();
    assert!(
        unplaced.is_empty(),
        "crates outside the layout (services/<stage>, services/common, ipc-types, supervisor, lockstep, the root): {unplaced:?}"
    );
    let violations = check(&crates, &sources, ALLOWED_DEV_EDGES);
    assert!(
        violations.is_empty(),
        "{} layering violation(s):\n{}",
        violations.len(),
        violations.join("\n")
    );
}

#[test]
fn the_checker_reports_planted_violations() {
    // The classification, on paths only.
    assert_eq!(classify("Cargo.toml"), Group::Runner);
    assert_eq!(classify("lockstep/Cargo.toml"), Group::Runner);
    assert_eq!(classify("ipc-types/Cargo.toml"), Group::IpcTypes);
    assert_eq!(classify("supervisor/Cargo.toml"), Group::Supervisor);
    assert_eq!(classify("services/common/field/Cargo.toml"), Group::Common);
    assert_eq!(classify("services/common/config/Cargo.toml"), Group::Common);
    assert_eq!(classify("services/common/a/b/Cargo.toml"), Group::Common);
    assert_eq!(
        classify("services/sim/Cargo.toml"),
        Group::Stage("sim".into())
    );
    assert_eq!(
        classify("services/sim/camera/Cargo.toml"),
        Group::Stage("sim".into())
    );
    assert_eq!(
        classify("services/vision/Cargo.toml"),
        Group::Stage("vision".into())
    );
    assert_eq!(classify("services/Cargo.toml"), Group::Other);
    assert_eq!(classify("tools/x/Cargo.toml"), Group::Other);

    let stage = |s: &str| Group::Stage(s.to_string());
    let krate = |name: &str, group: Group, deps: &[(&str, Kind)]| Crate {
        name: name.to_string(),
        group,
        deps: deps.iter().map(|(d, k)| (d.to_string(), *k)).collect(),
    };
    use Kind::{Build, Dev, Normal};
    let crates = vec![
        krate(
            "ipc-types",
            Group::IpcTypes,
            &[("field", Normal), ("field", Dev)],
        ),
        krate(
            "field",
            Group::Common,
            &[("ipc-types", Normal), ("tracker", Normal)],
        ),
        krate("patterns", Group::Common, &[("vision", Dev)]),
        krate(
            "sim",
            stage("sim"),
            &[("field", Normal), ("sim-camera", Normal)],
        ),
        krate(
            "sim-camera",
            stage("sim"),
            &[("sim", Dev), ("field", Normal)],
        ),
        krate(
            "tracker",
            stage("tracker"),
            &[("field", Normal), ("serde", Normal)],
        ),
        krate(
            "logger",
            stage("logger"),
            &[("tracker", Normal), ("sim", Build)],
        ),
        krate("planner", stage("planner"), &[("sim", Dev)]),
        krate("vision", stage("vision"), &[("tracker", Dev)]),
        krate(
            "supervisor",
            Group::Supervisor,
            &[("ipc-types", Normal), ("logger", Normal), ("tracker", Dev)],
        ),
        krate(
            "lockstep",
            Group::Runner,
            &[("sim", Normal), ("planner", Normal)],
        ),
        krate(
            "ssl-stack",
            Group::Runner,
            &[("vision", Dev), ("sim", Normal)],
        ),
    ];
    let allowed: &[(&str, &str, &str)] = &[
        ("planner", "sim", "planted, in use"),
        ("vision", "sim", "planted, stale"),
    ];
    let source = |krate: &str, file: &str, lines: &[&str]| Source {
        krate: krate.to_string(),
        file: file.to_string(),
        shown: format!("services/{krate}/{file}"),
        text: lines.join("\n"),
    };
    let sources = vec![
        source(
            "vision",
            "src/lib.rs",
            &[
                "//! The vision library: no runtime::x here",
                "use iceoryx2::prelude::*;",
                "fn f() -> u64 {",
                "    // runtime::x",
                "    /// runtime::clock",
                "    let my_runtime = 1;",
                "    let y = my_runtime_x::z();",
                "    let z = crate::not_runtime::z();",
                "    let x = runtime::clock::monotonic_ns();",
                "    x",
                "}",
            ],
        ),
        source(
            "vision",
            "src/nested/mod.rs",
            &[
                "use runtime;",
                "use runtime::{Input, Output};",
                "use iceoryx2_bb_log::info;",
            ],
        ),
        source(
            "vision",
            "src/main.rs",
            &["use iceoryx2::prelude::*;", "use runtime::topics;"],
        ),
        source("vision", "src/bin/tool.rs", &["use runtime::topics;"]),
        source("lockstep", "src/lib.rs", &["use runtime::topics;"]),
    ];

    let violations = check(&crates, &sources, allowed);
    let expected = [
        format!("[{RULE_5}] ipc-types (ipc-types) -> field (workspace member) [normal]"),
        format!("[{RULE_4}] field (common) -> tracker (stage tracker) [normal]"),
        format!("[{RULE_1}] logger (stage logger) -> tracker (stage tracker) [normal]"),
        format!("[{RULE_1}] logger (stage logger) -> sim (stage sim) [build]"),
        format!("[{RULE_2_UNLISTED}] vision (stage vision) -> tracker (stage tracker) [dev]"),
        format!("[{RULE_3}] supervisor (supervisor) -> logger (stage logger) [normal]"),
        format!(
            "[{RULE_2_STALE}] ALLOWED_DEV_EDGES entry vision -> sim (\"planted, stale\") is \
             stale: no dev-dependency between these stages; remove it"
        ),
        format!(
            "[{RULE_6}] vision (stage vision) services/vision/src/lib.rs:2: use iceoryx2::prelude::*;"
        ),
        format!(
            "[{RULE_6}] vision (stage vision) services/vision/src/lib.rs:9: \
             let x = runtime::clock::monotonic_ns();"
        ),
        format!(
            "[{RULE_6}] vision (stage vision) services/vision/src/nested/mod.rs:1: use runtime;"
        ),
        format!(
            "[{RULE_6}] vision (stage vision) services/vision/src/nested/mod.rs:2: \
             use runtime::{{Input, Output}};"
        ),
        format!(
            "[{RULE_6}] vision (stage vision) services/vision/src/nested/mod.rs:3: \
             use iceoryx2_bb_log::info;"
        ),
    ];
    assert_eq!(violations, expected, "got:\n{}", violations.join("\n"));

    // The boundary check alone.
    assert!(names_ipc("use runtime::clock;"));
    assert!(names_ipc("x(::runtime::topics::STATS)"));
    assert!(names_ipc("use iceoryx2::prelude::*;"));
    assert!(!names_ipc("let my_runtime = 1;"));
    assert!(!names_ipc("let my_runtime_x = runtime_y;"));
    assert!(!names_ipc("let runtime = start(); drop(runtime);"));
    assert!(!names_ipc("let iceoryx2x = 0;"));
}
