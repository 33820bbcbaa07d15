//! The simulated cell in process (`driver = "sim"`): the physics of
//! [`trical_core::sim::physics::CellPhysics`] behind the same [`RobotLink`] and [`Probe`]
//! traits as the real devices, with injectable faults, and no sockets, ports or timing.
//! Used by `trical demo`, `trical measure` with a `sim` cell, the tests and notebooks.
//! [`crate::sim::loopback`] puts the same physics behind the real protocols.

use std::sync::{Arc, Mutex};

use trical_core::sim::Unmodelled;
use trical_core::sim::physics::{CellPhysics, MotionRefused, PhysicsOptions};
use trical_core::{Artifact, Frame, Joints, RobotModel};

use crate::devices::{DeviceError, Probe, RobotLink};

/// Faults to inject.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    /// Every device call after this many fails with `Disconnected` (a pulled cable).
    pub drop_after_calls: Option<usize>,
    /// Every n-th probe read returns an indicator error (a flaky indicator).
    pub flaky_probe_every: Option<usize>,
}

#[derive(Debug)]
struct State {
    physics: CellPhysics,
    faults: Faults,
    calls: usize,
    reads: usize,
}

impl State {
    fn call(&mut self) -> Result<(), DeviceError> {
        self.calls += 1;
        if self.faults.drop_after_calls.is_some_and(|n| self.calls > n) {
            return Err(DeviceError::Disconnected {
                device: "simulated cell".into(),
                reason: "injected drop".into(),
            });
        }
        Ok(())
    }
}

/// A refusal as the KRL program reports it.
fn refused(r: MotionRefused) -> DeviceError {
    DeviceError::Refused {
        code: r.code(),
        reason: r.reason(),
    }
}

/// A handle on the simulated cell; clone it to get the robot and the probe.
#[derive(Debug, Clone)]
pub struct SimCell {
    state: Arc<Mutex<State>>,
}

impl SimCell {
    /// A cell with robot `truth` at joints `home` (rad), the balls of `artifact`, the
    /// default physics (repeatability 1e-3°) seeded with `seed`.
    pub fn new(truth: &RobotModel, artifact: &Artifact, home: Joints, seed: u64) -> SimCell {
        SimCell::with_physics(CellPhysics::new(
            truth,
            Some(artifact),
            home.map(f64::to_degrees),
            PhysicsOptions {
                seed,
                ..PhysicsOptions::default()
            },
        ))
    }

    /// A cell around a given physics (its seed, repeatability, probe, start joints).
    pub fn with_physics(physics: CellPhysics) -> SimCell {
        SimCell {
            state: Arc::new(Mutex::new(State {
                physics,
                faults: Faults::default(),
                calls: 0,
                reads: 0,
            })),
        }
    }

    fn with<T>(&self, f: impl FnOnce(&mut State) -> T) -> Result<T, DeviceError> {
        let mut s = self.state.lock().map_err(|_| DeviceError::Disconnected {
            device: "simulated cell".into(),
            reason: "state poisoned".into(),
        })?;
        Ok(f(&mut s))
    }

    /// Inject faults from now on.
    pub fn set_faults(&self, faults: Faults) {
        let _ = self.with(|s| {
            s.faults = faults;
            s.calls = 0;
        });
    }

    /// Set the σ of the robot's repeatability (the error between the reported and the
    /// actual joints after each motion), degrees per joint (default 1e-3°, ≈ 0.03 mm RP
    /// at the TCP); 0 makes the reported joints exact. Takes effect from the next motion.
    pub fn set_encoder_noise_deg(&self, sigma_deg: f64) {
        let _ = self.with(|s| s.physics.set_repeatability_deg(sigma_deg.abs()));
    }

    /// Give the true robot errors no calibration model can represent (cyclic joint errors:
    /// `trical_core::sim::true_robot::TrueRobot::set_unmodelled`).
    pub fn set_unmodelled(&self, unmodelled: Unmodelled) {
        let _ = self.with(|s| s.physics.set_unmodelled(unmodelled));
    }

    /// The actual TCP of the true robot.
    pub fn actual_tcp(&self) -> Option<Frame> {
        self.with(|s| s.physics.actual_tcp()).ok()
    }

    /// Simulated motion time so far (motions and settling), s.
    pub fn motion_seconds(&self) -> f64 {
        self.with(|s| s.physics.motion_seconds()).unwrap_or(0.0)
    }

    /// A copy of the physics now (for comparing with another wrapper).
    pub fn physics(&self) -> Option<CellPhysics> {
        self.with(|s| s.physics.clone()).ok()
    }
}

impl RobotLink for SimCell {
    async fn set_payload(&mut self, kg: f64) -> Result<(), DeviceError> {
        self.with(|s| {
            s.call()?;
            s.physics.set_payload_mass(kg);
            Ok(())
        })?
    }

    async fn joints(&mut self) -> Result<[f64; 6], DeviceError> {
        self.with(|s| {
            s.call()?;
            Ok(s.physics.joints_reported())
        })?
    }

    async fn ptp(&mut self, q_deg: [f64; 6], vel_percent: u8) -> Result<(), DeviceError> {
        self.with(|s| {
            s.call()?;
            s.physics.move_ptp(q_deg, vel_percent).map_err(refused)?;
            Ok(())
        })?
    }

    async fn move_tool(&mut self, d_mm: [f64; 3], vel_percent: u8) -> Result<(), DeviceError> {
        self.with(|s| {
            s.call()?;
            let delta = Frame::translation(d_mm[0], d_mm[1], d_mm[2]);
            s.physics.move_tool(&delta, vel_percent).map_err(refused)?;
            Ok(())
        })?
    }
}

impl Probe for SimCell {
    async fn read(&mut self) -> Result<[Option<f64>; 3], DeviceError> {
        self.with(|s| {
            s.call()?;
            s.reads += 1;
            if s.faults
                .flaky_probe_every
                .is_some_and(|n| n > 0 && s.reads % n == 0)
            {
                return Err(DeviceError::Indicator {
                    index: 2,
                    reason: "garbage from the indicator (injected)".into(),
                });
            }
            Ok(s.physics.readings())
        })?
    }
}
