use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, assert_size};

/// Widest image a camera frame holds.
pub const MAX_CAMERA_WIDTH: usize = 1280;
/// Tallest image a camera frame holds.
pub const MAX_CAMERA_HEIGHT: usize = 1024;
/// Bytes of one RGB8 pixel.
pub const RGB8_BYTES_PER_PIXEL: usize = 3;
/// Capacity of the pixel buffer: a full 1280 x 1024 RGB8 image.
pub const MAX_CAMERA_BYTES: usize = MAX_CAMERA_WIDTH * MAX_CAMERA_HEIGHT * RGB8_BYTES_PER_PIXEL;

/// Pixel encodings a camera frame can carry.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, strum::FromRepr)]
pub enum PixelFormat {
    /// Three bytes a pixel: red, green, blue.
    Rgb8 = 0,
}

/// One image from one camera. Pixel (0, 0) is the top-left corner; row `y` starts at
/// byte `y * stride_bytes`.
///
/// Only the first `height` rows of `width` pixels are meaningful: the rest of the
/// buffer holds whatever an earlier image left there, because clearing 3.9 MB per frame
/// would cost more than the rest of the hop.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, ZeroCopySend)]
pub struct CameraFrame {
    /// Common header; `camera_frame_id` is this image's own id.
    pub header: FrameHeader,
    /// Which camera took the image.
    pub camera_id: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Bytes from the start of one row to the start of the next.
    pub stride_bytes: u32,
    /// A [`PixelFormat`].
    pub pixel_format: u32,
    /// Keeps the pixel buffer 8-byte aligned.
    pub reserved: u32,
    /// Row-major pixel data.
    pub pixels: [u8; MAX_CAMERA_BYTES],
}
assert_size!(CameraFrame, 3_932_216);

/// Why a camera frame's description of its image cannot be trusted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraFrameError {
    /// Width or height is zero.
    EmptyImage,
    /// Width or height exceeds what the frame can hold.
    TooLarge {
        /// Claimed width.
        width: u32,
        /// Claimed height.
        height: u32,
    },
    /// A row is shorter than `width` pixels.
    StrideTooSmall {
        /// Claimed stride.
        stride_bytes: u32,
        /// Bytes a row needs.
        needed: u32,
    },
    /// `height` rows of `stride_bytes` do not fit in the pixel buffer.
    StrideTooLarge {
        /// Claimed stride.
        stride_bytes: u32,
    },
    /// The pixel format is not one this version knows.
    UnknownPixelFormat(u32),
}

impl core::fmt::Display for CameraFrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::EmptyImage => write!(f, "camera frame has zero width or height"),
            Self::TooLarge { width, height } => write!(
                f,
                "camera frame of {width}x{height} exceeds {MAX_CAMERA_WIDTH}x{MAX_CAMERA_HEIGHT}"
            ),
            Self::StrideTooSmall {
                stride_bytes,
                needed,
            } => write!(
                f,
                "camera frame stride {stride_bytes} is below the {needed} bytes a row needs"
            ),
            Self::StrideTooLarge { stride_bytes } => write!(
                f,
                "camera frame stride {stride_bytes} overflows the {MAX_CAMERA_BYTES}-byte buffer"
            ),
            Self::UnknownPixelFormat(format) => {
                write!(f, "camera frame has unknown pixel format {format}")
            }
        }
    }
}

impl std::error::Error for CameraFrameError {}

impl CameraFrame {
    /// Checks that width, height, stride and format describe an image inside the buffer.
    pub fn validate(&self) -> Result<(), CameraFrameError> {
        if self.width == 0 || self.height == 0 {
            return Err(CameraFrameError::EmptyImage);
        }
        if self.width as usize > MAX_CAMERA_WIDTH || self.height as usize > MAX_CAMERA_HEIGHT {
            return Err(CameraFrameError::TooLarge {
                width: self.width,
                height: self.height,
            });
        }
        if PixelFormat::from_repr(self.pixel_format).is_none() {
            return Err(CameraFrameError::UnknownPixelFormat(self.pixel_format));
        }
        let needed = self.width * RGB8_BYTES_PER_PIXEL as u32;
        if self.stride_bytes < needed {
            return Err(CameraFrameError::StrideTooSmall {
                stride_bytes: self.stride_bytes,
                needed,
            });
        }
        let end = (self.height as usize - 1) * self.stride_bytes as usize + needed as usize;
        if end > MAX_CAMERA_BYTES {
            return Err(CameraFrameError::StrideTooLarge {
                stride_bytes: self.stride_bytes,
            });
        }
        Ok(())
    }

    /// Describes a tightly packed RGB8 image of `width` x `height`.
    pub fn set_rgb8_layout(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        self.stride_bytes = width * RGB8_BYTES_PER_PIXEL as u32;
        self.pixel_format = PixelFormat::Rgb8 as u32;
    }

    /// The meaningful bytes of row `y`, or `None` outside the image.
    pub fn row(&self, y: u32) -> Option<&[u8]> {
        if y >= self.height || self.validate().is_err() {
            return None;
        }
        let start = y as usize * self.stride_bytes as usize;
        self.pixels
            .get(start..start + self.width as usize * RGB8_BYTES_PER_PIXEL)
    }
}

impl core::fmt::Debug for CameraFrame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("CameraFrame")
            .field("header", &self.header)
            .field("camera_id", &self.camera_id)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("stride_bytes", &self.stride_bytes)
            .field("pixel_format", &self.pixel_format)
            .finish_non_exhaustive()
    }
}

impl crate::Frame for CameraFrame {
    fn header(&self) -> &FrameHeader {
        &self.header
    }
    fn header_mut(&mut self) -> &mut FrameHeader {
        &mut self.header
    }
    /// Resets the description, not the 3.9 MB of pixels: a publisher writes every
    /// meaningful row anyway.
    fn clear(&mut self) {
        self.header = FrameHeader::default();
        self.camera_id = 0;
        self.set_rgb8_layout(0, 0);
        self.reserved = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(width: u32, height: u32) -> Box<CameraFrame> {
        let mut frame = bytemuck::zeroed_box::<CameraFrame>();
        frame.set_rgb8_layout(width, height);
        frame
    }

    #[test]
    fn full_size_image_is_valid() {
        assert_eq!(frame(1280, 1024).validate(), Ok(()));
        assert_eq!(frame(640, 512).validate(), Ok(()));
    }

    #[test]
    fn bad_dimensions_are_named() {
        assert_eq!(frame(0, 10).validate(), Err(CameraFrameError::EmptyImage));
        assert_eq!(
            frame(1281, 10).validate(),
            Err(CameraFrameError::TooLarge {
                width: 1281,
                height: 10
            })
        );
        let mut narrow = frame(100, 10);
        narrow.stride_bytes = 299;
        assert_eq!(
            narrow.validate(),
            Err(CameraFrameError::StrideTooSmall {
                stride_bytes: 299,
                needed: 300
            })
        );
        let mut wide = frame(1280, 1024);
        wide.stride_bytes += 1;
        assert_eq!(
            wide.validate(),
            Err(CameraFrameError::StrideTooLarge { stride_bytes: 3841 })
        );
        let mut odd = frame(10, 10);
        odd.pixel_format = 9;
        assert_eq!(odd.validate(), Err(CameraFrameError::UnknownPixelFormat(9)));
        assert!(odd.row(0).is_none());
    }

    #[test]
    fn rows_follow_the_stride() {
        let mut image = frame(4, 2);
        image.stride_bytes = 16;
        image.pixels[16] = 42;
        assert_eq!(image.row(1).map(|row| row[0]), Some(42));
        assert_eq!(image.row(1).map(<[u8]>::len), Some(12));
        assert!(image.row(2).is_none());
    }
}
