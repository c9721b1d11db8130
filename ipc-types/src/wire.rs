//! `bool` and enum fields as shared memory holds them: plain integers, checked on read.
//!
//! A subscriber reads bytes that another process wrote. A Rust `bool` whose byte is
//! not 0 or 1, or an enum whose discriminant names no variant, is undefined behaviour
//! the moment it is read, so a publisher that writes garbage (a bug, a mismatched
//! build, a hostile process of the same user) must not be able to produce one.
//! [`WireBool`] and [`WireEnum`] are integers on the wire; [`WireBool::get`] and
//! [`WireEnum::get`] return `None` for a value that is neither, and a reader treats
//! such a message as invalid (the control process holds the robot, the drive refuses
//! the command).
//!
//! In JSON (recordings) they read and write as the `bool` or the variant they hold,
//! so a recording looks as it did before; an invalid value is written as its number.

use iceoryx2::prelude::*;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;

/// A `bool` in one byte: 0 is `false`, 1 is `true`, anything else is invalid.
#[derive(Clone, Copy, PartialEq, Eq, Default)]
#[repr(transparent)]
pub struct WireBool(u8);

// SAFETY: one `u8`, laid out as one in every process built from this crate.
unsafe impl ZeroCopySend for WireBool {
    unsafe fn type_name() -> &'static str {
        "vs::WireBool"
    }
}

impl WireBool {
    /// `false`.
    pub const FALSE: Self = Self(0);
    /// `true`.
    pub const TRUE: Self = Self(1);

    /// The value, or `None` when the byte is neither 0 nor 1.
    pub fn get(self) -> Option<bool> {
        match self.0 {
            0 => Some(false),
            1 => Some(true),
            _ => None,
        }
    }

    /// Whether the value is exactly `true`: an invalid byte reads as `false`. Use it
    /// where `false` is the safe reading; use [`WireBool::get`] where it is not.
    pub fn is_true(self) -> bool {
        self.0 == 1
    }

    /// The raw byte, as written.
    pub fn raw(self) -> u8 {
        self.0
    }

    /// A value from a raw byte (tests of hostile input).
    pub fn from_raw(byte: u8) -> Self {
        Self(byte)
    }
}

impl From<bool> for WireBool {
    fn from(b: bool) -> Self {
        Self(u8::from(b))
    }
}

impl PartialEq<bool> for WireBool {
    fn eq(&self, other: &bool) -> bool {
        self.get() == Some(*other)
    }
}

impl fmt::Debug for WireBool {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.get() {
            Some(b) => b.fmt(f),
            None => write!(f, "invalid({})", self.0),
        }
    }
}

impl Serialize for WireBool {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.get() {
            Some(b) => s.serialize_bool(b),
            None => s.serialize_u8(self.0),
        }
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum BoolOrByte {
    Bool(bool),
    Byte(u8),
}

impl<'de> Deserialize<'de> for WireBool {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(match BoolOrByte::deserialize(d)? {
            BoolOrByte::Bool(b) => b.into(),
            BoolOrByte::Byte(b) => Self(b),
        })
    }
}

/// An enum that travels as a `u32` code.
pub trait WireCode: Copy + Sized + 'static {
    /// The iceoryx2 type name of the wire field (the same on both ends).
    const WIRE_TYPE_NAME: &'static str;
    /// The variant's code.
    fn code(self) -> u32;
    /// The variant of `code`, if there is one.
    fn from_code(code: u32) -> Option<Self>;
    /// Every variant with its name, in code order.
    const VARIANTS: &'static [(&'static str, Self)];
}

/// Implements [`WireCode`] for a fieldless enum with the listed variants, coded by
/// their discriminants. The list must name every variant: an exhaustive `match` over
/// it makes a variant added to the enum and not to the list a compile error, not a
/// value that silently reads as invalid.
#[macro_export]
macro_rules! wire_code {
    ($ty:ty, $name:literal, [$($variant:ident),+ $(,)?]) => {
        impl $crate::wire::WireCode for $ty {
            const WIRE_TYPE_NAME: &'static str = $name;
            const VARIANTS: &'static [(&'static str, Self)] =
                &[$((stringify!($variant), <$ty>::$variant)),+];
            fn code(self) -> u32 {
                // Exhaustive: the list below is the whole enum.
                match self {
                    $(<$ty>::$variant => <$ty>::$variant as u32,)+
                }
            }
            fn from_code(code: u32) -> Option<Self> {
                const VARIANTS: &[$ty] = &[$(<$ty>::$variant),+];
                VARIANTS.iter().copied().find(|v| *v as u32 == code)
            }
        }
    };
}

/// An enum field on the wire: its code as a `u32`.
#[repr(transparent)]
pub struct WireEnum<T: WireCode> {
    code: u32,
    _variant: PhantomData<T>,
}

// SAFETY: a `u32` (the marker is zero-sized); the type name is the one `T` declares for
// its wire form, identical in every process built from this crate.
unsafe impl<T: WireCode> ZeroCopySend for WireEnum<T> {
    unsafe fn type_name() -> &'static str {
        T::WIRE_TYPE_NAME
    }
}

impl<T: WireCode> WireEnum<T> {
    /// The variant, or `None` when the code names none.
    pub fn get(self) -> Option<T> {
        T::from_code(self.code)
    }

    /// The raw code, as written.
    pub fn raw(self) -> u32 {
        self.code
    }

    /// A value from a raw code (tests of hostile input).
    pub fn from_raw(code: u32) -> Self {
        Self {
            code,
            _variant: PhantomData,
        }
    }
}

impl<T: WireCode> From<T> for WireEnum<T> {
    fn from(v: T) -> Self {
        Self::from_raw(v.code())
    }
}

impl<T: WireCode + Default> Default for WireEnum<T> {
    fn default() -> Self {
        T::default().into()
    }
}

impl<T: WireCode> Clone for WireEnum<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T: WireCode> Copy for WireEnum<T> {}

impl<T: WireCode> PartialEq for WireEnum<T> {
    fn eq(&self, other: &Self) -> bool {
        self.code == other.code
    }
}

impl<T: WireCode> Eq for WireEnum<T> {}

impl<T: WireCode> PartialEq<T> for WireEnum<T> {
    fn eq(&self, other: &T) -> bool {
        self.code == other.code()
    }
}

impl<T: WireCode + fmt::Debug> fmt::Debug for WireEnum<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.get() {
            Some(v) => v.fmt(f),
            None => write!(f, "invalid({})", self.code),
        }
    }
}

impl<T: WireCode + Serialize> Serialize for WireEnum<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.get() {
            Some(v) => v.serialize(s),
            None => s.serialize_u32(self.code),
        }
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum VariantOrCode<T> {
    Variant(T),
    Code(u32),
}

impl<'de, T: WireCode + Deserialize<'de>> Deserialize<'de> for WireEnum<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(match VariantOrCode::<T>::deserialize(d)? {
            VariantOrCode::Variant(v) => v.into(),
            VariantOrCode::Code(c) => Self::from_raw(c),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MeasurementStatus;

    #[test]
    fn a_byte_that_is_neither_0_nor_1_is_no_bool() {
        assert_eq!(WireBool::from(true).get(), Some(true));
        assert_eq!(WireBool::from(false).get(), Some(false));
        let garbage = WireBool::from_raw(0x5a);
        assert_eq!(garbage.get(), None);
        assert!(!garbage.is_true());
        assert_eq!(format!("{garbage:?}"), "invalid(90)");
    }

    #[test]
    fn a_code_that_names_no_variant_is_no_enum() {
        let s: WireEnum<MeasurementStatus> = MeasurementStatus::NoFrame.into();
        assert_eq!(s.get(), Some(MeasurementStatus::NoFrame));
        assert!(s == MeasurementStatus::NoFrame);
        assert_eq!(WireEnum::<MeasurementStatus>::from_raw(77).get(), None);
        assert_eq!(
            WireEnum::<MeasurementStatus>::from_raw(u32::MAX).get(),
            None
        );
    }

    #[test]
    fn json_keeps_the_plain_form_and_writes_garbage_as_its_number() {
        let s: WireEnum<MeasurementStatus> = MeasurementStatus::NoTarget.into();
        assert_eq!(serde_json::to_string(&s).unwrap(), "\"NoTarget\"");
        assert_eq!(
            serde_json::from_str::<WireEnum<MeasurementStatus>>("\"NoTarget\"").unwrap(),
            s
        );
        assert_eq!(serde_json::to_string(&WireBool::TRUE).unwrap(), "true");
        assert_eq!(serde_json::to_string(&WireBool::from_raw(7)).unwrap(), "7");
        assert_eq!(
            serde_json::from_str::<WireBool>("7").unwrap(),
            WireBool::from_raw(7)
        );
        let bad = WireEnum::<MeasurementStatus>::from_raw(9);
        let json = serde_json::to_string(&bad).unwrap();
        assert_eq!(
            serde_json::from_str::<WireEnum<MeasurementStatus>>(&json).unwrap(),
            bad
        );
    }
}
