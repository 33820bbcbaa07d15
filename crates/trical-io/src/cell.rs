//! The cell file (`cell.toml`, `docs/formats.md`): which robot and indicators a campaign
//! talks to, how centring behaves, which artifact is on the table, and the cell's
//! collision model (optional: only planning needs it). Relative paths in it are relative
//! to the cell file's folder.
//!
//! It is also the one cell setup ([`Cell::connect`]): the robot link, the probe and the
//! campaign settings a cell file describes, for either driver, built here once for the
//! CLI and the Python bindings alike.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use thiserror::Error;
use tokio_serial::SerialStream;
use trical_core::collision::CollisionModel;
use trical_core::sim::physics::{CellPhysics, HOME_DEG, PhysicsOptions};
use trical_core::{Artifact, RobotModel, TrackerSetup};

use crate::campaign::CampaignSettings;
use crate::centering::CenteringSettings;
use crate::devices::{DeviceError, Probe, RobotLink};
use crate::files::{IoError, read_text};
use crate::kvp::client::{KvpClient, KvpOptions};
use crate::kvp::link::{KrlOptions, KrlRobot};
use crate::sim::in_process::SimCell;
use crate::sylvac::probe::{ProbeSetupError, SylvacProbe};

/// `[robot]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// `kukavarproxy` or `sim`.
    pub driver: String,
    /// Controller address (KUKAVARPROXY), `host:port`.
    #[serde(default)]
    pub address: String,
    /// The robot model file.
    pub model: PathBuf,
    /// `driver = "sim"` only: the true robot the simulated cell moves (default: `model`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<PathBuf>,
    /// Largest difference between a PTP target and the joints the controller reports
    /// after it, degrees (default 0.01°: ten times a small arm's repeatability). A
    /// controller that reports otherwise is lying or not moving, and the campaign stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub readback_tolerance_deg: Option<f64>,
}

/// `[probe]`: the three indicators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSection {
    /// Serial ports of indicators 1, 2, 3 (`/dev/ttyUSB0`, `COM3`, …).
    pub ports: Vec<String>,
    /// Baud rate (Sylvac: 4800, 7E2).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// The TCP-frame coordinate each reading is, sign first (`+x`, `-z`, …).
    pub axes: Vec<String>,
    /// Reply timeout, ms.
    #[serde(default = "default_timeout")]
    pub timeout_ms: u64,
}

impl Default for ProbeSection {
    /// No ports yet; 4800 baud, axes +x +y +z, 1000 ms (the TriCal probe's Sylvacs).
    fn default() -> Self {
        Self {
            ports: Vec::new(),
            baud: default_baud(),
            axes: ["+x", "+y", "+z"].map(String::from).to_vec(),
            timeout_ms: default_timeout(),
        }
    }
}

fn default_baud() -> u32 {
    4800
}
fn default_timeout() -> u64 {
    1000
}

/// `[centering]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CenteringSection {
    /// Stop when every |reading| is below this, µm.
    pub tolerance_um: f64,
    /// Largest relative move per step, mm.
    pub max_step_mm: f64,
    /// Give up after this many moves.
    pub max_iterations: usize,
    /// Moves allowed per pose with an indicator out of contact (default
    /// [`crate::centering::DEFAULT_CONTACT_MOVES`]; 0: stop at the first ERR3).
    #[serde(default = "default_contact_moves")]
    pub contact_moves: usize,
    /// Aim each pose by the model error the recorded poses measured, up to this many mm
    /// (default [`trical_core::approach::DEFAULT_MAX_CORRECTION_MM`]; 0: send the plan's
    /// joints unchanged, the thesis' procedure).
    #[serde(default = "default_correct_approach_mm")]
    pub correct_approach_mm: f64,
}

fn default_contact_moves() -> usize {
    crate::centering::DEFAULT_CONTACT_MOVES
}

fn default_correct_approach_mm() -> f64 {
    trical_core::approach::DEFAULT_MAX_CORRECTION_MM
}

/// `[artifact]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtifactSection {
    /// The artifact file.
    pub file: PathBuf,
}

/// `[live]`: where `trical measure --live` may listen besides loopback.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveSection {
    /// `IP:PORT`, e.g. `0.0.0.0:8765` to show the campaign on the plant network.
    pub bind: String,
}

/// A whole cell file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cell {
    /// The robot.
    pub robot: RobotSection,
    /// The indicators.
    pub probe: ProbeSection,
    /// Centring.
    pub centering: CenteringSection,
    /// The artifact.
    pub artifact: ArtifactSection,
    /// The collision model (`None`: the file has no `[collision]`; see [`Cell::collision`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision: Option<CollisionModel>,
    /// The laser tracker of the validation step (`None`: the file has no `[tracker]`; see
    /// [`Cell::tracker`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracker: Option<TrackerSetup>,
    /// The live view's address beyond loopback (`None`: the file has no `[live]`; the
    /// view stays on this PC, [`crate::live_view`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub live: Option<LiveSection>,
    /// The file this cell was read from (for messages; empty when parsed from text).
    #[serde(skip)]
    pub file: PathBuf,
}

/// Why a cell could not be set up: what and where, typed so that the front ends map it
/// to their own failures (the CLI's exit status 3 for a device, 1 for the file).
#[derive(Debug, Error)]
pub enum CellError {
    /// A file the cell names (robot model, artifact) could not be read or is invalid.
    #[error(transparent)]
    File(#[from] IoError),
    /// Planning needs the collision model and the cell file has none.
    #[error("cell file {} has no [collision] section, which planning needs", .path.display())]
    NoCollision {
        /// The cell file.
        path: PathBuf,
    },
    /// Validation poses and the tracker calibration need the tracker and the cell file has
    /// none.
    #[error(
        "cell file {} has no [tracker] section, which validation and tracker poses need (docs/formats.md)",
        .path.display()
    )]
    NoTracker {
        /// The cell file.
        path: PathBuf,
    },
    /// The live view cannot listen where it was asked to.
    #[error("cell file {}: {source}", .path.display())]
    Live {
        /// The cell file.
        path: PathBuf,
        /// Why not.
        #[source]
        source: crate::live_view::LiveAddrError,
    },
    /// The operation does not apply to this cell's driver.
    #[error("cell file {}: {reason}", .path.display())]
    Driver {
        /// The cell file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// A device could not be reached or set up.
    #[error("{device}: {source}")]
    Device {
        /// Which device, as the cell file names it (controller address, indicator ports).
        device: String,
        /// What went wrong.
        #[source]
        source: DeviceError,
    },
}

/// How to connect beyond what the cell file says.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ConnectOptions {
    /// Seed of the simulated cell (`driver = "sim"`).
    pub seed: u64,
    /// Joints the simulated arm starts at, degrees (`None`: the KUKA home).
    pub home_deg: Option<[f64; 6]>,
    /// Accept-residual centring: stop once every |reading| is below this, mm.
    pub accept_below_mm: Option<f64>,
    /// The placement of the artifact on the table (index, 0 = home; see
    /// [`trical_core::Artifact::placement_index`]). `None`: a real cell measures the
    /// home placement; the simulated cell has every placement's balls and measures all.
    pub placement: Option<usize>,
    /// The payload on the probe, kg, for a plan with payloads (see
    /// [`crate::campaign::CampaignSettings::payload_kg`]). `None`: the simulated cell
    /// changes it itself; a real cell refuses such a plan's first payload change.
    pub payload_kg: Option<f64>,
    /// Serve the campaign live to Foxglove here ([`Cell::live_address`]).
    pub live: Option<SocketAddr>,
}

/// The robot of a connected cell: the simulated one or the KRL program over KUKAVARPROXY.
#[derive(Debug)]
pub enum CellRobot {
    /// `driver = "sim"`.
    Sim(SimCell),
    /// `driver = "kukavarproxy"`.
    Krl(Box<KrlRobot>),
}

/// The probe of a connected cell: the simulated one or three Sylvac serial lines.
#[derive(Debug)]
pub enum CellProbe {
    /// `driver = "sim"`.
    Sim(SimCell),
    /// `driver = "kukavarproxy"`.
    Sylvac(Box<SylvacProbe<SerialStream>>),
}

impl RobotLink for CellRobot {
    async fn set_payload(&mut self, kg: f64) -> Result<(), DeviceError> {
        match self {
            CellRobot::Sim(s) => s.set_payload(kg).await,
            CellRobot::Krl(k) => k.set_payload(kg).await,
        }
    }

    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        match self {
            CellRobot::Sim(s) => s.joints().await,
            CellRobot::Krl(k) => k.joints().await,
        }
    }

    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError> {
        match self {
            CellRobot::Sim(s) => s.ptp(q_deg, vel_percent).await,
            CellRobot::Krl(k) => k.ptp(q_deg, vel_percent).await,
        }
    }

    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError> {
        match self {
            CellRobot::Sim(s) => s.move_tool(d_mm, vel_percent).await,
            CellRobot::Krl(k) => k.move_tool(d_mm, vel_percent).await,
        }
    }
}

impl Probe for CellProbe {
    async fn read(&mut self) -> Result<[Option<f64>; 3], DeviceError> {
        match self {
            CellProbe::Sim(s) => s.read().await,
            CellProbe::Sylvac(p) => p.read().await,
        }
    }
}

/// A cell ready for a campaign: its robot, its probe and the campaign settings.
#[derive(Debug)]
pub struct Connected {
    /// The robot link.
    pub robot: CellRobot,
    /// The probe.
    pub probe: CellProbe,
    /// Centring from `[centering]`, speeds by default.
    pub settings: CampaignSettings,
    /// The simulated cell (`driver = "sim"`), for its motion time.
    pub sim: Option<SimCell>,
}

/// The client options for a cell's controller: the reply timeout is the probe's, but at
/// least 1 s (a controller answers within milliseconds; a shorter one only fails).
fn kvp_options(probe: &ProbeSection) -> KvpOptions {
    KvpOptions {
        timeout: Duration::from_millis(probe.timeout_ms.max(1000)),
        ..KvpOptions::default()
    }
}

/// Open the three indicators of a `[probe]` section, failures as [`CellError::Device`].
pub fn open_probe_section(section: &ProbeSection) -> Result<SylvacProbe<SerialStream>, CellError> {
    SylvacProbe::open(section).map_err(|e| {
        let device = format!("indicators {}", section.ports.join(", "));
        let source = match e {
            ProbeSetupError::Open(d) => d,
            ProbeSetupError::Config(reason) => DeviceError::Protocol {
                device: device.clone(),
                reason,
            },
        };
        CellError::Device { device, source }
    })
}

/// Connect to a controller at `address` running the KRL program and to the indicators of
/// `probe`: the real cell, or the simulated one on loopback (its
/// [`crate::sim::loopback::SimulatedCell::probe_section`]). Must run inside a tokio runtime.
pub async fn connect_devices(
    address: &str,
    probe: &ProbeSection,
) -> Result<(KrlRobot, SylvacProbe<SerialStream>), CellError> {
    let device = || format!("robot controller {address}");
    let client = KvpClient::connect_str(address, kvp_options(probe))
        .await
        .map_err(|e| CellError::Device {
            device: device(),
            source: DeviceError::Disconnected {
                device: address.to_string(),
                reason: e.to_string(),
            },
        })?;
    let robot = KrlRobot::new(client, KrlOptions::default())
        .await
        .map_err(|source| CellError::Device {
            device: device(),
            source,
        })?;
    let probe = open_probe_section(probe)?;
    Ok((robot, probe))
}

impl Cell {
    /// Parse and validate a cell file; relative paths are resolved against its folder.
    pub fn read(path: &Path) -> Result<Cell, IoError> {
        let text = read_text(path)?;
        let invalid = |problem| IoError::Invalid {
            path: path.to_path_buf(),
            problem,
        };
        let mut cell: Cell = toml::from_str(&text).map_err(|e| {
            invalid(trical_core::CoreError::ModelSyntax {
                message: format!("cell: {}", e.to_string().trim_end()),
            })
        })?;
        if let Some(c) = &cell.collision {
            c.validate().map_err(invalid)?;
        }
        if let Some(t) = &cell.tracker {
            t.validate().map_err(invalid)?;
        }
        cell.file = path.to_path_buf();
        let bad = |field: &str, reason: String| {
            invalid(trical_core::CoreError::model_invalid(
                trical_core::error::ModelKind::Cell,
                field,
                reason,
            ))
        };
        if cell.probe.ports.len() != 3 || cell.probe.axes.len() != 3 {
            return Err(bad(
                "probe",
                "exactly three ports and three axes are required".into(),
            ));
        }
        for a in &cell.probe.axes {
            if !matches!(a.as_str(), "+x" | "-x" | "+y" | "-y" | "+z" | "-z") {
                return Err(bad(
                    "probe.axes",
                    format!("`{a}` is not one of +x -x +y -y +z -z"),
                ));
            }
        }
        // One rule for the settings: the campaign's own (finite, positive, in range).
        cell.campaign_settings(None)
            .validate()
            .map_err(|e| bad(e.field, e.reason))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        for p in [&mut cell.robot.model, &mut cell.artifact.file]
            .into_iter()
            .chain(cell.robot.truth.as_mut())
        {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        }
        if let Some(l) = &cell.live {
            crate::live_view::parse("[live] bind", &l.bind)
                .map_err(|e| bad("live.bind", e.to_string()))?;
        }
        if !matches!(cell.robot.driver.as_str(), "sim" | "kukavarproxy") {
            return Err(bad(
                "robot.driver",
                format!("`{}` is not `sim` or `kukavarproxy`", cell.robot.driver),
            ));
        }
        Ok(cell)
    }

    /// The collision model, which planning needs; a typed error naming the file if the
    /// cell has none.
    pub fn collision(&self) -> Result<&CollisionModel, CellError> {
        self.collision
            .as_ref()
            .ok_or_else(|| CellError::NoCollision {
                path: self.file.clone(),
            })
    }

    /// The laser tracker (`[tracker]`), which validation poses and the tracker calibration
    /// need; a typed error naming the file if the cell has none.
    pub fn tracker(&self) -> Result<&TrackerSetup, CellError> {
        self.tracker.as_ref().ok_or_else(|| CellError::NoTracker {
            path: self.file.clone(),
        })
    }

    /// The laser tracker with its nests: the cell's `nests_xyz_mm`, else the artifact's
    /// (the artifact file is read for them); nests stay `None` when neither gives them.
    pub fn tracker_with_nests(&self) -> Result<TrackerSetup, CellError> {
        let t = self.tracker()?;
        if t.nests_xyz_mm.is_some() {
            return Ok(t.clone());
        }
        Ok(t.with_nests_from(&crate::read_artifact(&self.artifact.file)?))
    }

    /// The campaign settings of this cell: centring from `[centering]` (with an optional
    /// accept-residual bound), speeds by default.
    pub fn campaign_settings(&self, accept_below_mm: Option<f64>) -> CampaignSettings {
        let c = &self.centering;
        CampaignSettings {
            centering: CenteringSettings {
                tolerance_mm: c.tolerance_um * 1e-3,
                max_step_mm: c.max_step_mm,
                max_iterations: c.max_iterations,
                accept_below_mm,
                contact_moves: c.contact_moves,
            },
            correct_approach_mm: (c.correct_approach_mm != 0.0).then_some(c.correct_approach_mm),
            readback_tolerance_deg: self
                .robot
                .readback_tolerance_deg
                .unwrap_or(CampaignSettings::default().readback_tolerance_deg),
            ..CampaignSettings::default()
        }
    }

    /// The true robot (`[robot] truth`, else `model`) and the artifact of a simulated
    /// cell.
    pub fn sim_truth(&self) -> Result<(RobotModel, Artifact), CellError> {
        let truth_path = self.robot.truth.as_ref().unwrap_or(&self.robot.model);
        let truth = crate::read_robot(truth_path)?;
        let artifact = crate::read_artifact(&self.artifact.file)?;
        Ok((truth, artifact))
    }

    /// Open the real indicators of `[probe]` (mastering); a simulated cell has none.
    pub fn open_probe(&self) -> Result<SylvacProbe<SerialStream>, CellError> {
        if self.robot.driver == "sim" {
            return Err(CellError::Driver {
                path: self.file.clone(),
                reason: "driver = \"sim\": the simulated probe is mastered by construction; \
                         mastering talks to real indicators"
                    .into(),
            });
        }
        open_probe_section(&self.probe)
    }

    /// Where the live view listens: `requested` (`--live ADDR`, `None` for a bare
    /// `--live`) under the rule of [`crate::live_view::address`], with this file's
    /// `[live] bind` as the one address beyond loopback it allows.
    pub fn live_address(&self, requested: Option<&str>) -> Result<SocketAddr, CellError> {
        let live = |source| CellError::Live {
            path: self.file.clone(),
            source,
        };
        let allowed = self
            .live
            .as_ref()
            .map(|l| crate::live_view::parse("[live] bind", &l.bind))
            .transpose()
            .map_err(live)?;
        crate::live_view::address(requested, allowed).map_err(live)
    }

    /// Set up the cell for a campaign: the simulated cell (`driver = "sim"`, its own probe)
    /// or the controller at `[robot] address` and the indicators of `[probe]`, with the
    /// campaign settings of [`Cell::campaign_settings`]. Must run inside a tokio runtime.
    pub async fn connect(&self, opts: &ConnectOptions) -> Result<Connected, CellError> {
        let mut settings = self.campaign_settings(opts.accept_below_mm);
        settings.placement = match opts.placement {
            None if self.robot.driver == "sim" => None,
            k => Some(k.unwrap_or(0)),
        };
        settings.payload_kg = opts.payload_kg;
        settings.live = opts.live;
        if self.robot.driver == "sim" {
            let (truth, artifact) = self.sim_truth()?;
            // Degrees straight into the physics: no radian round trip in the joints.
            let sim = SimCell::with_physics(CellPhysics::new(
                &truth,
                Some(&artifact),
                opts.home_deg.unwrap_or(HOME_DEG),
                PhysicsOptions {
                    seed: opts.seed,
                    ..PhysicsOptions::default()
                },
            ));
            return Ok(Connected {
                robot: CellRobot::Sim(sim.clone()),
                probe: CellProbe::Sim(sim.clone()),
                settings,
                sim: Some(sim),
            });
        }
        let (robot, probe) = connect_devices(&self.robot.address, &self.probe).await?;
        Ok(Connected {
            robot: CellRobot::Krl(Box::new(robot)),
            probe: CellProbe::Sylvac(Box::new(probe)),
            settings,
            sim: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thesis_cell_reads_and_resolves_its_paths() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cells/thesis-cell.toml");
        let c = Cell::read(&p).unwrap();
        assert!(c.robot.model.exists(), "{}", c.robot.model.display());
        assert!(c.artifact.file.exists());
        assert_eq!(c.probe.baud, 4800);
        assert_eq!(c.collision().unwrap().boxes.len(), 2);
        crate::read_robot(&c.robot.model).unwrap();
        crate::read_artifact(&c.artifact.file).unwrap();
    }

    #[test]
    fn a_cell_without_collision_connects_but_cannot_plan() {
        let dir = tempfile::tempdir().unwrap();
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
        let good = std::fs::read_to_string(data.join("cells/thesis-cell.toml")).unwrap();
        let bare = good[..good.find("[collision]").unwrap()]
            .replace("\"../", &format!("\"{}/", data.display()));
        let p = dir.path().join("bare.toml");
        std::fs::write(&p, bare).unwrap();
        let c = Cell::read(&p).unwrap();
        assert!(c.collision.is_none());
        let e = c.collision().unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "cell file {} has no [collision] section, which planning needs",
                p.display()
            )
        );
        // The simulated cell connects with its own probe and the file's centring.
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let home = [10.0, -80.0, 85.0, 0.0, 40.0, 5.0];
        let mut conn = rt
            .block_on(c.connect(&ConnectOptions {
                seed: 3,
                home_deg: Some(home),
                accept_below_mm: Some(0.01),
                placement: None,
                payload_kg: None,
                live: None,
            }))
            .unwrap();
        assert!(conn.sim.is_some());
        assert_eq!(
            conn.settings.placement, None,
            "the simulated cell has every placement"
        );
        assert_eq!(conn.settings.centering.tolerance_mm, 3.0e-3);
        assert_eq!(conn.settings.centering.accept_below_mm, Some(0.01));
        let q = rt.block_on(conn.robot.joints()).unwrap();
        assert_eq!(q, home);
        // Mastering needs real indicators.
        let e = c.open_probe().unwrap_err().to_string();
        assert!(
            e.contains("bare.toml") && e.contains("mastered by construction"),
            "{e}"
        );
    }

    #[test]
    fn the_tracker_section_reads_with_the_artifacts_nests_and_is_required_by_name() {
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
        let p = data.join("cells/thesis-cell.toml");
        let c = Cell::read(&p).unwrap();
        let t = c.tracker().unwrap();
        assert_eq!(t.acceptance_half_angle_deg, 30.0);
        assert!(t.nests_xyz_mm.is_none());
        // The cell gives no nests: the artifact's.
        let art = crate::read_artifact(&c.artifact.file).unwrap();
        assert!(art.nests_xyz_mm.is_some());
        assert_eq!(
            c.tracker_with_nests().unwrap().nests_xyz_mm,
            art.nests_xyz_mm
        );
        let dir = tempfile::tempdir().unwrap();
        let good = std::fs::read_to_string(&p)
            .unwrap()
            .replace("\"../", &format!("\"{}/", data.display()));
        // The cell's own nests win.
        let own = good.replace(
            "acceptance_half_angle_deg = 30.0",
            "acceptance_half_angle_deg = 30.0\nnests_xyz_mm = [[0, 0, 0], [100, 0, 0], [0, 100, 0]]",
        );
        let q = dir.path().join("own.toml");
        std::fs::write(&q, own).unwrap();
        let n = Cell::read(&q)
            .unwrap()
            .tracker_with_nests()
            .unwrap()
            .nests_xyz_mm;
        assert_eq!(
            n,
            Some([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
        );
        // No [tracker]: the typed error names the file.
        let start = good.find("[tracker]").unwrap();
        let end = good.find("[collision]").unwrap();
        let bare = format!("{}{}", &good[..start], &good[end..]);
        let q = dir.path().join("no-tracker.toml");
        std::fs::write(&q, bare).unwrap();
        let c = Cell::read(&q).unwrap();
        let e = c.tracker().unwrap_err();
        assert!(matches!(e, CellError::NoTracker { .. }));
        assert_eq!(
            e.to_string(),
            format!(
                "cell file {} has no [tracker] section, which validation and tracker poses need (docs/formats.md)",
                q.display()
            )
        );
        // Invalid values are refused on read, naming the file and the field.
        for (from, to, field) in [
            (
                "acceptance_half_angle_deg = 30.0",
                "acceptance_half_angle_deg = 95.0",
                "tracker.acceptance_half_angle_deg",
            ),
            (
                "xyz_mm = [850.0, -20.0, 250.0]",
                "xyz_mm = [850.0, nan, 250.0]",
                "tracker.xyz_mm",
            ),
        ] {
            assert!(good.contains(from), "{from}");
            let q = dir.path().join("bad.toml");
            std::fs::write(&q, good.replace(from, to)).unwrap();
            let e = Cell::read(&q).unwrap_err().to_string();
            assert!(e.contains("bad.toml") && e.contains(field), "{e}");
        }
        let q = dir.path().join("bad.toml");
        std::fs::write(&q, good.replace("[tracker]", "[tracker]\nheight = 1")).unwrap();
        let e = Cell::read(&q).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("height"), "{e}");
    }

    /// `[live] bind` is the one address beyond loopback `--live` may use; a bad one is
    /// refused on read, naming the field.
    #[test]
    fn the_live_view_stays_on_loopback_unless_the_cell_file_names_an_address() {
        let dir = tempfile::tempdir().unwrap();
        let good = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cells/thesis-cell.toml"),
        )
        .unwrap();
        let p = dir.path().join("cell.toml");
        std::fs::write(&p, &good).unwrap();
        let plain = Cell::read(&p).unwrap();
        assert_eq!(
            plain.live_address(None).unwrap(),
            crate::live_view::DEFAULT_ADDR
        );
        let e = plain.live_address(Some("0.0.0.0:8765")).unwrap_err();
        assert!(matches!(e, CellError::Live { .. }));
        let msg = e.to_string();
        assert!(
            msg.contains("cell.toml") && msg.contains("[live] bind"),
            "{msg}"
        );
        std::fs::write(&p, format!("{good}\n[live]\nbind = \"0.0.0.0:8765\"\n")).unwrap();
        let open = Cell::read(&p).unwrap();
        assert_eq!(open.live_address(None).unwrap().to_string(), "0.0.0.0:8765");
        assert!(open.live_address(Some("0.0.0.0:8765")).is_ok());
        assert!(open.live_address(Some("10.1.2.3:8765")).is_err());
        assert!(open.live_address(Some("127.0.0.1:0")).is_ok());
        std::fs::write(&p, format!("{good}\n[live]\nbind = \"cell-pc:8765\"\n")).unwrap();
        let e = Cell::read(&p).unwrap_err().to_string();
        assert!(e.contains("cell.toml") && e.contains("live.bind"), "{e}");
    }

    #[test]
    fn bad_cells_are_refused_with_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cell.toml");
        let good = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cells/thesis-cell.toml"),
        )
        .unwrap();
        std::fs::write(
            &p,
            good.replace(
                "axes = [\"+x\", \"+y\", \"+z\"]",
                "axes = [\"+x\", \"+y\", \"up\"]",
            ),
        )
        .unwrap();
        let e = Cell::read(&p).unwrap_err().to_string();
        assert!(e.contains("cell.toml") && e.contains("probe.axes"), "{e}");
        std::fs::write(
            &p,
            good.replace("clearance_mm = 5.0", "clearance_mm = -1.0"),
        )
        .unwrap();
        let e = Cell::read(&p).unwrap_err().to_string();
        assert!(e.contains("clearance_mm"), "{e}");
    }

    #[test]
    fn impossible_centring_and_readback_settings_are_refused_naming_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cell.toml");
        let good = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cells/thesis-cell.toml"),
        )
        .unwrap();
        let step = good
            .lines()
            .find(|l| l.trim_start().starts_with("max_step_mm"))
            .unwrap();
        for (bad, field) in [
            ("max_step_mm = inf", "centering.max_step_mm"),
            ("max_step_mm = nan", "centering.max_step_mm"),
            ("max_step_mm = 0.0", "centering.max_step_mm"),
        ] {
            std::fs::write(&p, good.replace(step, bad)).unwrap();
            let e = Cell::read(&p).unwrap_err().to_string();
            assert!(e.contains("cell.toml") && e.contains(field), "{bad}: {e}");
        }
        let with = |v: &str| {
            good.replacen(
                "[robot]",
                &format!("[robot]\nreadback_tolerance_deg = {v}"),
                1,
            )
        };
        std::fs::write(&p, with("-0.01")).unwrap();
        let e = Cell::read(&p).unwrap_err().to_string();
        assert!(e.contains("robot.readback_tolerance_deg"), "{e}");
        std::fs::write(&p, with("0.05")).unwrap();
        let c = Cell::read(&p).unwrap();
        assert_eq!(c.campaign_settings(None).readback_tolerance_deg, 0.05);
        std::fs::write(&p, &good).unwrap();
        let c = Cell::read(&p).unwrap();
        assert_eq!(c.campaign_settings(None).readback_tolerance_deg, 0.01);
    }
}
