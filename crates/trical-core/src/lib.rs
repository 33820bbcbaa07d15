#![doc = include_str!("../README.md")]
// Library code returns typed errors, never panics; long functions are split into steps.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

pub mod accuracy;
pub mod approach;
pub mod artifact;
pub mod batch;
pub mod cell_layout;
pub mod chain;
pub mod collision;
pub mod compensate;
pub mod detmax;
pub mod error;
pub mod frame;
pub mod identifiable;
pub mod identify;
pub mod ik;
pub mod jacobian;
pub mod joint_noise;
pub mod model;
pub mod observability;
pub mod observation;
pub mod params;
pub mod plan;
pub mod plan_tracker;
pub mod predict;
pub mod prior;
pub mod robust;
pub mod serial_chain;
pub mod sim;
pub mod simd;
pub mod term_selection;
pub mod tracker;
pub mod validate;

pub use artifact::{Artifact, Ball, PLACEMENT_ID_STRIDE, Placement};
pub use chain::{Chain, Joints, Link, Workspace};
pub use error::{CoreError, Result};
pub use frame::Frame;
pub use identify::{Estimate, Identification, IdentifyOptions, identify};
pub use ik::{Config, Elbow, IkSolution, IkSolutions, Shoulder, Wrist};
pub use model::{FrameSpec, Gravity, Identify, Joint, Payload, RobotModel};
pub use observability::Observability;
pub use observation::{BallMeasurement, Observation, PointMeasurement, Source};
pub use params::{ParamId, ParamKind, Unit};
pub use predict::{PredictOptions, Prediction, PredictionBand, predict_accuracy, predict_from_fit};
pub use tracker::TrackerSetup;

/// The shipped robot models, for the unit tests.
#[cfg(test)]
pub(crate) mod test_models {
    /// `data/robots/<file>`, parsed.
    pub(crate) fn shipped(file: &str) -> crate::RobotModel {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/robots")
            .join(file);
        let text = std::fs::read_to_string(path).expect("data file");
        crate::RobotModel::from_toml_str(&text).expect("valid model")
    }
}
