//! The match configuration: one TOML file with built-in defaults, read by the
//! supervisor and by every stage.
//!
//! Every key is optional; a key this version does not know, or a value of the wrong
//! type, is an error that names the key and its line. The supervisor resolves the file
//! and its flags into one configuration and hands every stage the same resolved file.
//!
//! The file's top-level sections (`[match]`, `[field]`, `[camera]`, `[robot]`,
//! `[supervisor]`) are checked here. Each stage's own section is a [`StageConfig`] of
//! the stage's library, which the stage binary reads at start and checks on its own
//! with `--check-config FILE`, as the supervisor asks before it starts any stage.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
pub use field::{Division, FieldConfig};
use ipc_types::TeamColor;
pub use patterns::PatternSet;
pub use robot_model::RobotModel;
use serde::{Deserialize, Serialize};

/// Environment variable that carries the prefix to stage processes.
pub const PREFIX_ENV: &str = "SSL_PREFIX";

/// Prefix used when none is given.
pub const DEFAULT_PREFIX: &str = "ssl";

/// Longest `supervisor.duration_s`: a year, beyond any match or soak run. A bound at
/// all keeps the value a [`std::time::Duration`], which holds at most about 5.8e11 years.
pub const MAX_DURATION_S: f64 = 365.0 * 24.0 * 3600.0;

/// Longest prefix. iceoryx2 names each event socket `<root>/<prefix>/<prefix>_<u128>.event`
/// and a Unix socket path has at most 107 bytes.
pub const MAX_PREFIX_LEN: usize = 20;

/// Checks a prefix name: letters, digits and `-`, at most [`MAX_PREFIX_LEN`]. iceoryx2
/// appends `_` and its own names, so one prefix can never be the start of another's
/// file names.
pub fn check_prefix(name: &str) -> Result<()> {
    let valid = !name.is_empty()
        && name.len() <= MAX_PREFIX_LEN
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-');
    if !valid {
        bail!(
            "prefix {name:?} must be 1 to {MAX_PREFIX_LEN} letters, digits or '-' \
             (it becomes part of socket paths, which are short)"
        );
    }
    Ok(())
}

/// A stage's own section of the match configuration (`[planner]`, `[radio]`...), as
/// the stage's library defines it: every key optional, unknown keys an error.
pub trait StageConfig: serde::de::DeserializeOwned {
    /// The section's name, without brackets.
    const SECTION: &'static str;

    /// Checks values that parse but make no sense; errors name the key.
    fn validate(&self) -> Result<()> {
        Ok(())
    }

    /// Checks, live, what this stage would use in the match `config` describes (the
    /// game controller reachable, packets arriving, an output open), for
    /// `supervisor check` before kickoff. Nothing by default.
    fn check_match(&self, _config: &MatchConfig) -> Vec<MatchCheck> {
        Vec::new()
    }
}

/// One thing a stage checked of the match it would play: what, and what it found
/// (`Err` when it does not work).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MatchCheck {
    /// What was checked, e.g. `game controller 127.0.0.1:10008`.
    pub what: String,
    /// What was found.
    pub outcome: std::result::Result<String, String>,
}

impl MatchCheck {
    /// A check that holds.
    pub fn ok(what: impl Into<String>, found: impl Into<String>) -> Self {
        Self {
            what: what.into(),
            outcome: Ok(found.into()),
        }
    }

    /// A check that fails.
    pub fn failed(what: impl Into<String>, why: impl Into<String>) -> Self {
        Self {
            what: what.into(),
            outcome: Err(why.into()),
        }
    }
}

impl std::fmt::Display for MatchCheck {
    /// `ok    what: found` or `FAIL  what: why`, one line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.outcome {
            Ok(found) => write!(f, "ok    {}: {found}", self.what),
            Err(why) => write!(f, "FAIL  {}: {why}", self.what),
        }
    }
}

/// The whole match configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MatchConfig {
    /// The game: who we are.
    #[serde(rename = "match")]
    pub game: GameConfig,
    /// The field: a preset and overrides.
    pub field: FieldConfig,
    /// The camera of the built-in world.
    pub camera: CameraConfig,
    /// Our robots: wheels, mass, limits.
    pub robot: RobotModel,
    /// How the supervisor runs and watches the stages.
    pub supervisor: SupervisorConfig,
    /// The simulator's own settings, read by the `sim` library ([`MatchConfig::section`]).
    pub sim: toml::Table,
    /// The vision stage's settings, read by the `vision` library.
    pub vision: toml::Table,
    /// The tracker's settings, read by the `tracker` library.
    pub tracker: toml::Table,
    /// The strategy's settings, read by the `strategy` library.
    pub strategy: toml::Table,
    /// The planner's settings, read by the `planner` library.
    pub planner: toml::Table,
    /// The radio's settings, read by the `radio` library.
    pub radio: toml::Table,
    /// The logger's settings, read by the `logger` library.
    pub logger: toml::Table,
    /// The viewer's settings (address, enabled), read by the `viewer` library.
    pub viewer: toml::Table,
    /// The team client's settings (the game controller's address, key, keeper), read
    /// by the `team-client` library.
    pub team_client: toml::Table,
}

/// Who we are, and where the world, the vision and the referee come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GameConfig {
    /// Our team's name, exactly as the game controller spells it in `TeamInfo.name`.
    pub team_name: String,
    /// Our team colour where no game controller names us.
    pub team_color: TeamColor,
    /// The robots' butterfly pattern table: `paper` (12 ids) or `standard` (16).
    pub patterns: PatternSet,
    /// The world: the built-in simulator, or an external one (grSim, the ER-Force
    /// simulator, a real field).
    pub world: WorldSource,
    /// Detections from our vision stage on camera frames, or ssl-vision packets.
    pub vision: VisionSource,
    /// The referee: the simulator's built-in game controller, or one on the network.
    pub referee: RefereeInput,
}

/// The name a team has when the configuration gives none.
pub const DEFAULT_TEAM_NAME: &str = "RoboFEI";

impl Default for GameConfig {
    fn default() -> Self {
        Self {
            team_name: DEFAULT_TEAM_NAME.to_owned(),
            team_color: TeamColor::default(),
            patterns: PatternSet::default(),
            world: WorldSource::default(),
            vision: VisionSource::default(),
            referee: RefereeInput::default(),
        }
    }
}

impl GameConfig {
    /// Our colour in the match `referee` describes: the team the game controller
    /// names `team_name`, else `team_color`.
    pub fn our_color(&self, referee: Option<&ipc_types::RefereeFrame>) -> TeamColor {
        referee
            .and_then(|referee| referee.color_named(&self.team_name))
            .unwrap_or(self.team_color)
    }
}

/// Where the world is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum WorldSource {
    /// The built-in simulator (`sim`).
    #[default]
    Sim,
    /// Outside this stack: no simulator runs.
    External,
}

/// Where detections come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum VisionSource {
    /// Our vision stage on camera frames.
    #[default]
    Camera,
    /// `SSL_WrapperPacket`s on the network, into the tracker; no camera, no vision stage.
    Network,
    /// A tracker's or autoref's `TrackerWrapperPacket`s on the network: the world
    /// already filtered, which the tracker stage only turns into our frame.
    Tracked,
}

/// Where the referee's state comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RefereeInput {
    /// The simulator's game controller, on the `referee` topic.
    #[default]
    Sim,
    /// A game controller's `Referee` packets, which the tracker publishes on the topic.
    Network,
}

impl GameConfig {
    /// The stages this configuration runs.
    pub fn stages(&self) -> Vec<ipc_types::StageId> {
        use strum::IntoEnumIterator;
        ipc_types::StageId::iter()
            .filter(|stage| match stage {
                ipc_types::StageId::Sim => self.world == WorldSource::Sim,
                ipc_types::StageId::Vision => self.vision == VisionSource::Camera,
                _ => true,
            })
            .collect()
    }

    /// The stage whose frames are the camera frames of the match: the simulator with
    /// the built-in world, else the tracker (network vision).
    pub fn source_stage(&self) -> ipc_types::StageId {
        match self.world {
            WorldSource::Sim => ipc_types::StageId::Sim,
            WorldSource::External => ipc_types::StageId::Tracker,
        }
    }
}

/// The built-in world's camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Frames per second; its period is the pipeline's deadline.
    pub fps: f64,
    /// Height of the cameras above the field, m.
    pub height_m: f64,
    /// Cameras: 1 over the whole field, or 2 each over a half (for Division A).
    pub count: u32,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 1024,
            fps: 60.0,
            height_m: 4.0,
            count: 1,
        }
    }
}

impl CameraConfig {
    /// The frame period, which every camera frame must reach the radio within.
    pub fn deadline_ns(&self) -> u64 {
        (1e9 / self.fps).round() as u64
    }
}

/// How the supervisor runs and watches the stages.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupervisorConfig {
    /// Name that isolates this stack's shared memory (`--prefix`).
    pub prefix: String,
    /// Seconds to play, then stop; 0 plays until stopped (`--duration`).
    pub duration_s: f64,
    /// No live table, for scripts (`--headless`).
    pub headless: bool,
    /// Where to write the JSON report at the end (`--report`).
    pub report: Option<PathBuf>,
    /// Directory of the stage binaries; by default the supervisor's own.
    pub bin_dir: Option<PathBuf>,
    /// A stage whose stats heartbeat is silent this long, once it reported ready, is
    /// killed and restarted (before it is ready, a 10 s start-up grace applies).
    pub heartbeat_timeout_ms: u64,
    /// Wait before the first restart of a stage that died.
    pub restart_backoff_initial_ms: u64,
    /// Longest wait between restarts of a stage that keeps dying.
    pub restart_backoff_max_ms: u64,
    /// Restarts within `crash_loop_window_s` that make a crash loop.
    pub crash_loop_restarts: u32,
    /// Window for counting restarts.
    pub crash_loop_window_s: u64,
    /// Runs every stage under SCHED_FIFO at this priority (1..=99; 0 is off,
    /// `--realtime` sets 20): scheduling outliers, not IPC, set the worst case on two
    /// cores. Needs CAP_SYS_NICE.
    pub realtime_priority: u32,
    /// How long a stage may take to exit after SIGTERM before it is killed. A stop has
    /// two phases (the simulator, then the rest), so Ctrl-C ends the match within
    /// twice this plus 0.1 s.
    pub stop_timeout_ms: u64,
    /// Keeps a warm standby of every stage: a spare process, loaded and waiting, that
    /// replaces a stage which dies within a frame, with no backoff (outside a crash
    /// loop). `supervisor restart STAGE` still starts a fresh process.
    pub warm_standby: bool,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            prefix: DEFAULT_PREFIX.to_owned(),
            duration_s: 0.0,
            headless: false,
            report: None,
            bin_dir: None,
            heartbeat_timeout_ms: 3_000,
            restart_backoff_initial_ms: 50,
            restart_backoff_max_ms: 5_000,
            crash_loop_restarts: 5,
            crash_loop_window_s: 30,
            realtime_priority: 0,
            stop_timeout_ms: 900,
            warm_standby: true,
        }
    }
}

impl MatchConfig {
    /// Parses a configuration; `origin` names the source in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        let config: Self = toml::from_str(text).with_context(|| format!("in {origin}"))?;
        config.validate().with_context(|| format!("in {origin}"))?;
        Ok(config)
    }

    /// Reads a configuration file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading config file {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Checks values that parse but make no sense; errors name the key.
    pub fn validate(&self) -> Result<()> {
        let name = &self.game.team_name;
        if name.trim().is_empty() || name.len() > ipc_types::TEAM_NAME_BYTES {
            bail!(
                "match.team_name = {name:?} must be 1..={} bytes, not blank",
                ipc_types::TEAM_NAME_BYTES
            );
        }
        let camera = &self.camera;
        if camera.width == 0 || camera.width as usize > ipc_types::MAX_CAMERA_WIDTH {
            bail!(
                "camera.width = {} is outside 1..={}",
                camera.width,
                ipc_types::MAX_CAMERA_WIDTH
            );
        }
        if camera.height == 0 || camera.height as usize > ipc_types::MAX_CAMERA_HEIGHT {
            bail!(
                "camera.height = {} is outside 1..={}",
                camera.height,
                ipc_types::MAX_CAMERA_HEIGHT
            );
        }
        if !(camera.fps.is_finite() && (1.0..=1000.0).contains(&camera.fps)) {
            bail!("camera.fps = {} is outside 1..=1000", camera.fps);
        }
        if !(1..=2).contains(&camera.count) {
            bail!("camera.count = {} must be 1 or 2", camera.count);
        }
        if !(camera.height_m.is_finite() && (1.0..=20.0).contains(&camera.height_m)) {
            bail!("camera.height_m = {} is outside 1..=20", camera.height_m);
        }
        self.field.validate().map_err(anyhow::Error::msg)?;
        self.robot.validate().map_err(anyhow::Error::msg)?;
        let game = &self.game;
        if game.world == WorldSource::External
            && (game.vision == VisionSource::Camera || game.referee != RefereeInput::Network)
        {
            bail!(
                "match.world = \"external\" needs match.vision = \"network\" (or \"tracked\") and match.referee = \"network\""
            );
        }
        let supervisor = &self.supervisor;
        check_prefix(&supervisor.prefix).context("supervisor.prefix")?;
        if !(supervisor.duration_s.is_finite()
            && (0.0..=MAX_DURATION_S).contains(&supervisor.duration_s))
        {
            bail!(
                "supervisor.duration_s = {} is outside 0..={MAX_DURATION_S} (0 plays until stopped)",
                supervisor.duration_s
            );
        }
        if supervisor.heartbeat_timeout_ms < 1_500 {
            bail!(
                "supervisor.heartbeat_timeout_ms = {} is shorter than the 1 s heartbeat plus margin (at least 1500)",
                supervisor.heartbeat_timeout_ms
            );
        }
        if supervisor.realtime_priority > 99 {
            bail!(
                "supervisor.realtime_priority = {} is outside 0..=99",
                supervisor.realtime_priority
            );
        }
        if !(1..=950).contains(&supervisor.stop_timeout_ms) {
            bail!(
                "supervisor.stop_timeout_ms = {} is outside 1..=950 (a stop must end within 2 s)",
                supervisor.stop_timeout_ms
            );
        }
        if supervisor.restart_backoff_initial_ms > supervisor.restart_backoff_max_ms {
            bail!(
                "supervisor.restart_backoff_initial_ms exceeds supervisor.restart_backoff_max_ms"
            );
        }
        Ok(())
    }

    /// A stage's own section, parsed and checked; errors name the section and the key.
    pub fn stage<C: StageConfig>(&self) -> Result<C> {
        let section: C = self.section(C::SECTION)?;
        section
            .validate()
            .with_context(|| format!("in section [{}]", C::SECTION))?;
        Ok(section)
    }

    /// A section parsed by `T`, unchecked ([`MatchConfig::stage`] checks); errors name
    /// the section and the key.
    pub fn section<T: serde::de::DeserializeOwned>(&self, name: &str) -> Result<T> {
        let table = match name {
            "sim" => &self.sim,
            "vision" => &self.vision,
            "tracker" => &self.tracker,
            "strategy" => &self.strategy,
            "planner" => &self.planner,
            "radio" => &self.radio,
            "logger" => &self.logger,
            "viewer" => &self.viewer,
            "team_client" => &self.team_client,
            other => bail!("no configuration section [{other}]"),
        };
        T::deserialize(toml::Value::Table(table.clone()))
            .with_context(|| format!("in section [{name}]"))
    }

    /// The configuration as TOML, as handed to the stages.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).context("serializing the match configuration")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn our_colour_is_the_one_the_controller_names_us() {
        use bytemuck::Zeroable;
        let config = MatchConfig::parse("[match]\nteam_name = \"TIGERs\"\n", "t").expect("valid");
        let mut referee = ipc_types::RefereeFrame::zeroed();
        // No controller, or one that does not name us: the configured colour.
        assert_eq!(config.game.our_color(None), TeamColor::Yellow);
        assert_eq!(config.game.our_color(Some(&referee)), TeamColor::Yellow);
        ipc_types::write_text(&mut referee.blue.name, "TIGERs");
        ipc_types::write_text(&mut referee.yellow.name, "ER-Force");
        assert_eq!(config.game.our_color(Some(&referee)), TeamColor::Blue);
        // Both named alike: ambiguous, so the configured colour.
        ipc_types::write_text(&mut referee.yellow.name, "TIGERs");
        assert_eq!(config.game.our_color(Some(&referee)), TeamColor::Yellow);
        for bad in ["\"\"", "\"  \"", &format!("{:?}", "x".repeat(33))] {
            let error = MatchConfig::parse(&format!("[match]\nteam_name = {bad}\n"), "t")
                .expect_err("bad name");
            let error = format!("{error:#}");
            assert!(error.contains("match.team_name"), "{error}");
        }
    }

    #[test]
    fn robot_limits_are_checked() {
        let error = MatchConfig::parse("[robot.limits]\nmax_kick_speed = 8.0\n", "t")
            .expect_err("above the league's kick speed");
        assert!(
            format!("{error:#}").contains("robot.limits.max_kick_speed = 8 m/s"),
            "{error:#}"
        );
        let error = MatchConfig::parse("[robot.limits]\nmax_angular_speed = -2.0\n", "t")
            .expect_err("negative");
        assert!(
            format!("{error:#}").contains("robot.limits.max_angular_speed = -2"),
            "{error:#}"
        );
    }

    #[test]
    fn the_assumed_ball_is_the_leagues_unless_set() {
        let config = MatchConfig::parse("", "t").expect("valid");
        assert_eq!(config.field.ball, ipc_types::BallModel::LEAGUE);
        let config = MatchConfig::parse("[field.ball]\nacc_roll = -0.5\n", "t").expect("valid");
        assert_eq!(config.field.ball.acc_roll, -0.5);
        assert_eq!(
            config.field.ball.acc_slide,
            ipc_types::BallModel::LEAGUE.acc_slide
        );
    }

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(
            MatchConfig::parse("", "test").expect("valid"),
            MatchConfig::default()
        );
    }

    #[test]
    fn keys_override_defaults() {
        let config = MatchConfig::parse(
            "[match]\nteam_color = \"blue\"\n[field]\ndivision = \"A\"\n[camera]\nwidth = 640\nheight = 512\n",
            "test",
        )
        .expect("valid");
        assert_eq!(config.game.team_color, TeamColor::Blue);
        assert_eq!(config.field.division, Division::A);
        assert_eq!(config.field.field().size.robots_per_team, 11);
        assert_eq!((config.camera.width, config.camera.height), (640, 512));
        assert_eq!(config.camera.fps, 60.0);
    }

    #[test]
    fn unknown_keys_are_named() {
        let error = format!(
            "{:#}",
            MatchConfig::parse("[camera]\nwidht = 640\n", "my.toml").expect_err("typo")
        );
        assert!(
            error.contains("widht") && error.contains("my.toml"),
            "{error}"
        );
        let error = format!(
            "{:#}",
            MatchConfig::parse("[cmaera]\n", "my.toml").expect_err("typo")
        );
        assert!(error.contains("cmaera"), "{error}");
    }

    #[test]
    fn wrong_types_and_values_are_named() {
        let error = format!(
            "{:#}",
            MatchConfig::parse("[camera]\nwidth = \"wide\"\n", "t").expect_err("type")
        );
        assert!(error.contains("width"), "{error}");
        let error = format!(
            "{:#}",
            MatchConfig::parse("[camera]\nwidth = 5000\n", "t").expect_err("range")
        );
        assert!(error.contains("camera.width"), "{error}");
        let error = format!(
            "{:#}",
            MatchConfig::parse("[match]\nteam_color = \"red\"\n", "t").expect_err("colour")
        );
        assert!(error.contains("team_color"), "{error}");
        let error = format!(
            "{:#}",
            MatchConfig::parse("[field]\ngoal_width = -1.0\n", "t").expect_err("goal")
        );
        assert!(error.contains("field.goal_width"), "{error}");
        let error = format!(
            "{:#}",
            MatchConfig::parse("[supervisor]\nprefix = \"a b\"\n", "t").expect_err("prefix")
        );
        assert!(error.contains("supervisor.prefix"), "{error}");
        let error = format!(
            "{:#}",
            MatchConfig::parse("[field.ball]\nacc_slide = 1.0\n", "t").expect_err("ball")
        );
        assert!(error.contains("field.ball.acc_slide"), "{error}");
        let error = format!(
            "{:#}",
            MatchConfig::parse("[field.ball]\nacc_slid = -1.0\n", "t").expect_err("typo")
        );
        assert!(error.contains("acc_slid"), "{error}");
    }

    #[test]
    fn duration_s_outside_what_a_duration_holds_is_refused_naming_the_key_and_value() {
        for (bad, shown) in [
            ("1e30", "1000000000000000000000000000000"),
            ("-1.0", "-1"),
            ("nan", "NaN"),
            ("inf", "inf"),
            ("31536000.5", "31536000.5"),
        ] {
            let error = format!(
                "{:#}",
                MatchConfig::parse(&format!("[supervisor]\nduration_s = {bad}\n"), "t")
                    .expect_err("bad duration")
            );
            assert!(
                error.contains(&format!("supervisor.duration_s = {shown} is outside")),
                "{bad}: {error}"
            );
        }
        let config = MatchConfig::parse(
            &format!("[supervisor]\nduration_s = {MAX_DURATION_S:.1}\n"),
            "t",
        )
        .expect("a year is a duration");
        assert_eq!(config.supervisor.duration_s, MAX_DURATION_S);
    }

    #[test]
    fn sources_choose_the_stages() {
        use ipc_types::StageId;
        let config = MatchConfig::parse(
            "[match]\nvision = \"network\"\nreferee = \"network\"\n",
            "t",
        )
        .expect("valid");
        assert!(!config.game.stages().contains(&StageId::Vision));
        assert!(config.game.stages().contains(&StageId::Sim));
        let external = MatchConfig::parse(
            "[match]\nworld = \"external\"\nvision = \"network\"\nreferee = \"network\"\n",
            "t",
        )
        .expect("valid");
        assert_eq!(external.game.stages().len(), 7);
        assert_eq!(external.game.source_stage(), StageId::Tracker);
        let error = format!(
            "{:#}",
            MatchConfig::parse("[match]\nworld = \"external\"\n", "t").expect_err("no vision")
        );
        assert!(error.contains("match.world"), "{error}");
    }

    #[test]
    fn resolved_config_round_trips() {
        let mut config = MatchConfig::default();
        config.supervisor.report = Some(PathBuf::from("/tmp/report.json"));
        config.camera.fps = 30.0;
        let text = config.to_toml().expect("serializable");
        assert_eq!(
            MatchConfig::parse(&text, "resolved").expect("valid"),
            config
        );
    }

    #[test]
    fn deadline_is_the_frame_period() {
        assert_eq!(CameraConfig::default().deadline_ns(), 16_666_667);
    }
}
