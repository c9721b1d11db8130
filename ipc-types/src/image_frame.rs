//! Camera -> vision: one image of up to 1280x720 RGB and the geometry to interpret it.

use crate::header::MessageHeader;
use crate::wire::WireEnum;
use iceoryx2::prelude::*;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeStruct, Serializer};
use serde::{Deserialize, Serialize};

/// Width of a new frame, pixels: the simulated camera's and the paper's Kinect's.
pub const DEFAULT_WIDTH_PX: u32 = 640;
/// Height of a new frame, pixels.
pub const DEFAULT_HEIGHT_PX: u32 = 480;
/// Largest width a frame can carry, pixels (720p, a common V4L2 mode).
pub const MAX_WIDTH_PX: u32 = 1280;
/// Largest height a frame can carry, pixels.
pub const MAX_HEIGHT_PX: u32 = 720;
/// Capacity of `pixels`: one RGB8 image of the largest size, 2,764,800 bytes.
pub const IMAGE_CAPACITY_BYTES: usize = (MAX_WIDTH_PX * MAX_HEIGHT_PX * 3) as usize;

/// Layout of `pixels`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u32)]
pub enum PixelFormat {
    /// 8-bit RGB, row-major, 3 bytes per pixel.
    #[default]
    Rgb8,
    /// 8-bit gray in the first `width * height` bytes.
    Gray8,
}

crate::wire_code!(PixelFormat, "vs::PixelFormat", [Rgb8, Gray8]);

/// One camera frame, with room for 2.8 MB of pixels: never build one on the stack; use
/// [`ImageFrame::new_boxed`], or loan it from shared memory and fill it in place.
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("vs::ImageFrame")]
#[repr(C)]
pub struct ImageFrame {
    /// Sequence and capture stamp.
    pub header: MessageHeader,
    /// Width in use, pixels (at most [`MAX_WIDTH_PX`]).
    pub width_px: u32,
    /// Height in use, pixels (at most [`MAX_HEIGHT_PX`]).
    pub height_px: u32,
    /// Pixel layout.
    pub format: WireEnum<PixelFormat>,
    /// Horizontal focal length, pixels.
    pub fx_px: f64,
    /// Vertical focal length, pixels.
    pub fy_px: f64,
    /// Principal point `u_0`, pixels.
    pub cx_px: f64,
    /// Principal point `v_0`, pixels.
    pub cy_px: f64,
    /// The pixels: the first [`ImageFrame::used_bytes`] are the image.
    pub pixels: [u8; IMAGE_CAPACITY_BYTES],
}

impl ImageFrame {
    /// An all-black 640x480 RGB frame on the heap.
    pub fn new_boxed() -> Box<Self> {
        let zeroed = Box::<Self>::new_zeroed();
        // SAFETY: every field is an integer, a float, or an array of those (the format
        // is a `u32` code; 0 is `PixelFormat::Rgb8`); all-zero bytes are a valid value
        // of each.
        let mut frame = unsafe { zeroed.assume_init() };
        frame.width_px = DEFAULT_WIDTH_PX;
        frame.height_px = DEFAULT_HEIGHT_PX;
        frame
    }

    /// Initialises a frame in place (for example in a loaned shared-memory sample) to
    /// all-black 640x480 RGB, without a 2.8 MB temporary.
    pub fn init_in_place(slot: &mut std::mem::MaybeUninit<Self>) -> &mut Self {
        // SAFETY: zeroing writes every byte of the slot; all-zero bytes are a valid
        // `ImageFrame` (see `new_boxed`), so the slot is initialised afterwards.
        let frame = unsafe {
            std::ptr::write_bytes(slot.as_mut_ptr(), 0, 1);
            slot.assume_init_mut()
        };
        frame.width_px = DEFAULT_WIDTH_PX;
        frame.height_px = DEFAULT_HEIGHT_PX;
        frame
    }

    /// Resets a frame's fields to those of [`ImageFrame::init_in_place`], keeping the
    /// pixels: writing the 2.8 MB of pixels costs more than the simulated camera's
    /// whole render of a 640x480 frame, inside every latency from its capture stamp.
    ///
    /// # Safety
    /// Every byte of `slot` must already be initialised: for example a shared-memory
    /// sample that this process filled with [`ImageFrame::init_in_place`] before, and
    /// that subscribers only read. (All bytes initialised is then a valid
    /// `ImageFrame`: every field is an integer, a float or an array of bytes.)
    pub unsafe fn reset_fields_in_place(slot: &mut std::mem::MaybeUninit<Self>) -> &mut Self {
        // SAFETY: the caller guarantees the bytes are initialised, and any initialised
        // bytes are a valid `ImageFrame` (see `new_boxed`).
        let frame = unsafe { slot.assume_init_mut() };
        frame.header = MessageHeader::new(0);
        (frame.width_px, frame.height_px) = (DEFAULT_WIDTH_PX, DEFAULT_HEIGHT_PX);
        frame.format = PixelFormat::Rgb8.into();
        (frame.fx_px, frame.fy_px, frame.cx_px, frame.cy_px) = (0.0, 0.0, 0.0, 0.0);
        frame
    }

    /// Bytes of `pixels` in use for the declared size and format (more than the
    /// capacity if the declared size is too large, or `usize::MAX` for a format code
    /// that names no format: check [`ImageFrame::fits`]).
    pub fn used_bytes(&self) -> usize {
        let px = self.width_px as usize * self.height_px as usize;
        match self.format.get() {
            Some(PixelFormat::Rgb8) => px * 3,
            Some(PixelFormat::Gray8) => px,
            None => usize::MAX,
        }
    }

    /// Whether the declared size is within [`MAX_WIDTH_PX`] x [`MAX_HEIGHT_PX`] and
    /// the format code names a format.
    pub fn fits(&self) -> bool {
        self.width_px <= MAX_WIDTH_PX
            && self.height_px <= MAX_HEIGHT_PX
            && self.format.get().is_some()
    }
}

const FIELDS: [&str; 9] = [
    "header",
    "width_px",
    "height_px",
    "format",
    "fx_px",
    "fy_px",
    "cx_px",
    "cy_px",
    "pixels",
];

impl Serialize for ImageFrame {
    /// The pixels in use are written as a byte string.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("ImageFrame", FIELDS.len())?;
        st.serialize_field("header", &self.header)?;
        st.serialize_field("width_px", &self.width_px)?;
        st.serialize_field("height_px", &self.height_px)?;
        st.serialize_field("format", &self.format)?;
        st.serialize_field("fx_px", &self.fx_px)?;
        st.serialize_field("fy_px", &self.fy_px)?;
        st.serialize_field("cx_px", &self.cx_px)?;
        st.serialize_field("cy_px", &self.cy_px)?;
        let used = self.used_bytes().min(IMAGE_CAPACITY_BYTES);
        st.serialize_field("pixels", &Bytes(&self.pixels[..used]))?;
        st.end()
    }
}

struct Bytes<'a>(&'a [u8]);

impl Serialize for Bytes<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(self.0)
    }
}

/// Deserialises into a box, so the 2.8 MB array is written in place on the
/// heap and never passes through the stack.
impl<'de> Deserialize<'de> for Box<ImageFrame> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct("ImageFrame", &FIELDS, FrameVisitor)
    }
}

struct FrameVisitor;

impl<'de> Visitor<'de> for FrameVisitor {
    type Value = Box<ImageFrame>;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("an ImageFrame")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut frame = ImageFrame::new_boxed();
        let mut pixels: Option<Vec<u8>> = None;
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "header" => frame.header = map.next_value()?,
                "width_px" => frame.width_px = map.next_value()?,
                "height_px" => frame.height_px = map.next_value()?,
                "format" => frame.format = map.next_value()?,
                "fx_px" => frame.fx_px = map.next_value()?,
                "fy_px" => frame.fy_px = map.next_value()?,
                "cx_px" => frame.cx_px = map.next_value()?,
                "cy_px" => frame.cy_px = map.next_value()?,
                "pixels" => pixels = Some(map.next_value::<ByteBuf>()?.0),
                other => return Err(de::Error::unknown_field(other, &FIELDS)),
            }
        }
        let pixels = pixels.ok_or_else(|| de::Error::missing_field("pixels"))?;
        if !frame.fits() || pixels.len() != frame.used_bytes() {
            return Err(de::Error::custom(format!(
                "{} pixel bytes do not match a {}x{} {:?} frame (at most {MAX_WIDTH_PX}x{MAX_HEIGHT_PX})",
                pixels.len(),
                frame.width_px,
                frame.height_px,
                frame.format
            )));
        }
        frame.pixels[..pixels.len()].copy_from_slice(&pixels);
        Ok(frame)
    }
}

/// A byte buffer that accepts bytes or a sequence of integers (JSON writes bytes as
/// an array).
struct ByteBuf(Vec<u8>);

impl<'de> Deserialize<'de> for ByteBuf {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ByteBuf;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("bytes")
            }
            fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<ByteBuf, E> {
                Ok(ByteBuf(v.to_vec()))
            }
            fn visit_byte_buf<E: de::Error>(self, v: Vec<u8>) -> Result<ByteBuf, E> {
                Ok(ByteBuf(v))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<ByteBuf, A::Error> {
                let mut out =
                    Vec::with_capacity(seq.size_hint().unwrap_or(0).min(IMAGE_CAPACITY_BYTES));
                while let Some(b) = seq.next_element::<u8>()? {
                    out.push(b);
                }
                Ok(ByteBuf(out))
            }
        }
        d.deserialize_bytes(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resetting_the_fields_keeps_the_pixels_and_clears_the_rest() {
        let mut frame = ImageFrame::new_boxed();
        frame.pixels[..4].copy_from_slice(&[1, 2, 3, 4]);
        frame.header = MessageHeader::new(9);
        frame.header.stamps.capture_ns = 5;
        (frame.width_px, frame.format, frame.fx_px) = (320, PixelFormat::Gray8.into(), 7.0);
        // SAFETY: a boxed frame is initialised in full.
        let slot = unsafe {
            &mut *(frame.as_mut() as *mut ImageFrame).cast::<std::mem::MaybeUninit<ImageFrame>>()
        };
        // SAFETY: as above.
        let reset = unsafe { ImageFrame::reset_fields_in_place(slot) };
        assert_eq!(&reset.pixels[..4], &[1, 2, 3, 4]);
        assert_eq!(
            (reset.header.sequence, reset.header.stamps.capture_ns),
            (0, 0)
        );
        assert_eq!(
            (reset.width_px, reset.height_px),
            (DEFAULT_WIDTH_PX, DEFAULT_HEIGHT_PX)
        );
        assert_eq!((reset.format, reset.fx_px), (PixelFormat::Rgb8.into(), 0.0));
    }
}
