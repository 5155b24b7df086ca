//! What can go wrong processing a frame. Every error names the bad value; nothing in
//! the pipeline panics on what a frame or a caller hands it.

use ipc_types::CameraFrameError;

/// Why a frame or an image could not be processed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VisionError {
    /// The frame's description of its image is invalid (zero or oversize dimensions,
    /// stride mismatch, unknown pixel format).
    #[error("bad camera frame: {0}")]
    Frame(#[from] CameraFrameError),
    /// A row of a validated frame lies outside its buffer (cannot happen for frames
    /// that pass validation; reported rather than trusted).
    #[error("camera frame row {row} lies outside the pixel buffer")]
    RowOutsideBuffer {
        /// The row.
        row: u32,
    },
    /// No camera model has the frame's camera id.
    #[error("camera id {camera_id} is not configured (configured: {configured:?})")]
    UnknownCamera {
        /// The frame's camera id.
        camera_id: u32,
        /// The ids of the configured cameras.
        configured: Vec<u32>,
    },
    /// The frame's size is not the size its camera model was calibrated for.
    #[error(
        "camera {camera_id} sent a {width} x {height} image, but its model is for {expected_width} x {expected_height}"
    )]
    CameraSizeMismatch {
        /// The camera.
        camera_id: u32,
        /// The frame's width.
        width: u32,
        /// The frame's height.
        height: u32,
        /// The model's width.
        expected_width: u32,
        /// The model's height.
        expected_height: u32,
    },
    /// A class-label image with zero or oversize dimensions.
    #[error("label image of {width} x {height} must have 1..=65535 rows and columns")]
    LabelImageSize {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
    /// A class-label image whose length is not width times height.
    #[error("label image of {width} x {height} needs {} labels, got {len}", width * height)]
    LabelImageLength {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// Labels given.
        len: usize,
    },
}
