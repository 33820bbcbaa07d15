#![doc = include_str!("../README.md")]

pub mod chain;
pub mod error;
pub mod frame;
pub mod ik;
pub mod model;
pub mod params;

pub use chain::{Chain, Joints, Link, Workspace};
pub use error::{CoreError, Result};
pub use frame::Frame;
pub use ik::{Config, Elbow, IkSolution, IkSolutions, Shoulder, Wrist};
pub use model::{FrameSpec, Gravity, Identify, Joint, Payload, RobotModel};
pub use params::{ParamId, ParamKind, Unit};
