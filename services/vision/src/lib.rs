//! Vision: camera pixels to detections of the ball and both teams' robots (paper
//! section 3: an MLP colour classifier baked into a lookup table, run-length blobs
//! with union-find, butterfly pattern reasoning with heuristics).

pub mod blobs;
pub mod butterfly;
pub mod calibration;
pub mod color;
pub mod error;
pub mod heuristics;
pub mod mlp;
pub mod pipeline;
pub mod reference;
pub mod samples;
pub mod table;

pub use blobs::{Blob, BlobDetector, BoundingBox, Run};
pub use color::{ColorClass, Hsv};
pub use error::VisionError;
pub use mlp::{Mlp, TrainConfig, TrainError};
pub use pipeline::{ConfigError, PhaseTimes, SetupError, Vision, VisionConfig};
pub use samples::{Sample, SampleError};
pub use table::{ColorTable, TableError, TableKind};
