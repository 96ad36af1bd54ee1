//! The numeric types a cloud file stores a coordinate in (PCD's `F`/`U`/`I` with a size, PLY's
//! named types), read from raw bytes as `f32`.

/// One stored numeric type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    F32,
    F64,
    U8,
    U16,
    U32,
    U64,
    I8,
    I16,
    I32,
    I64,
}

/// Byte order of a binary body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Endian {
    Little,
    Big,
}

impl Scalar {
    /// PCD's `TYPE` letter and `SIZE`; `None` for a combination PCD does not define.
    pub(crate) fn from_pcd(ty: &str, size: usize) -> Option<Scalar> {
        Some(match (ty, size) {
            ("F", 4) => Scalar::F32,
            ("F", 8) => Scalar::F64,
            ("U", 1) => Scalar::U8,
            ("U", 2) => Scalar::U16,
            ("U", 4) => Scalar::U32,
            ("U", 8) => Scalar::U64,
            ("I", 1) => Scalar::I8,
            ("I", 2) => Scalar::I16,
            ("I", 4) => Scalar::I32,
            ("I", 8) => Scalar::I64,
            _ => return None,
        })
    }

    /// PLY's type names, old (`float`) and new (`float32`) spellings.
    pub(crate) fn from_ply(name: &str) -> Option<Scalar> {
        Some(match name {
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            "uchar" | "uint8" => Scalar::U8,
            "ushort" | "uint16" => Scalar::U16,
            "uint" | "uint32" => Scalar::U32,
            "char" | "int8" => Scalar::I8,
            "short" | "int16" => Scalar::I16,
            "int" | "int32" => Scalar::I32,
            _ => return None,
        })
    }

    /// Whether the type is an integer (a PLY list's count must be).
    pub(crate) fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Bytes per value.
    pub(crate) fn size(self) -> usize {
        match self {
            Scalar::U8 | Scalar::I8 => 1,
            Scalar::U16 | Scalar::I16 => 2,
            Scalar::F32 | Scalar::U32 | Scalar::I32 => 4,
            Scalar::F64 | Scalar::U64 | Scalar::I64 => 8,
        }
    }

    /// The value at the start of `b` as `f32` (an `F32` bit for bit), `None` when `b` is
    /// shorter than the type.
    pub(crate) fn read_f32(self, b: &[u8], e: Endian) -> Option<f32> {
        Some(match self {
            Scalar::F32 => f32::from_bits(u32::from_bits_in(b, e)?),
            Scalar::F64 => f64::from_bits(u64::from_bits_in(b, e)?) as f32,
            Scalar::U8 => f32::from(*b.first()?),
            Scalar::I8 => f32::from(*b.first()? as i8),
            Scalar::U16 => f32::from(u16::from_bits_in(b, e)?),
            Scalar::I16 => f32::from(u16::from_bits_in(b, e)? as i16),
            Scalar::U32 => u32::from_bits_in(b, e)? as f32,
            Scalar::I32 => u32::from_bits_in(b, e)? as i32 as f32,
            Scalar::U64 => u64::from_bits_in(b, e)? as f32,
            Scalar::I64 => u64::from_bits_in(b, e)? as i64 as f32,
        })
    }

    /// The value at the start of `b` as an unsigned count (a PLY list length); `None` when `b`
    /// is short, the type is not an integer or the value is negative.
    pub(crate) fn read_count(self, b: &[u8], e: Endian) -> Option<u64> {
        match self {
            Scalar::U8 => b.first().map(|&v| u64::from(v)),
            Scalar::I8 => b.first().and_then(|&v| u64::try_from(v as i8).ok()),
            Scalar::U16 => u16::from_bits_in(b, e).map(u64::from),
            Scalar::I16 => u16::from_bits_in(b, e).and_then(|v| u64::try_from(v as i16).ok()),
            Scalar::U32 => u32::from_bits_in(b, e).map(u64::from),
            Scalar::I32 => u32::from_bits_in(b, e).and_then(|v| u64::try_from(v as i32).ok()),
            Scalar::U64 => u64::from_bits_in(b, e),
            Scalar::I64 => u64::from_bits_in(b, e).and_then(|v| u64::try_from(v as i64).ok()),
            Scalar::F32 | Scalar::F64 => None,
        }
    }
}

/// Unsigned integers read from the front of a slice in either byte order.
trait FromBitsIn: Sized {
    fn from_bits_in(b: &[u8], e: Endian) -> Option<Self>;
}

macro_rules! from_bits_in {
    ($t:ty) => {
        impl FromBitsIn for $t {
            fn from_bits_in(b: &[u8], e: Endian) -> Option<Self> {
                let bytes: [u8; std::mem::size_of::<$t>()] = b.get(..std::mem::size_of::<$t>())?.try_into().ok()?;
                Some(match e {
                    Endian::Little => <$t>::from_le_bytes(bytes),
                    Endian::Big => <$t>::from_be_bytes(bytes),
                })
            }
        }
    };
}
from_bits_in!(u16);
from_bits_in!(u32);
from_bits_in!(u64);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_reads_its_value_in_both_byte_orders() {
        let cases: [(Scalar, Vec<u8>, f32); 10] = [
            (Scalar::F32, 1.5f32.to_le_bytes().to_vec(), 1.5),
            (Scalar::F64, (-2.25f64).to_le_bytes().to_vec(), -2.25),
            (Scalar::U8, vec![200], 200.0),
            (Scalar::I8, vec![0xfe], -2.0),
            (Scalar::U16, 60_000u16.to_le_bytes().to_vec(), 60_000.0),
            (Scalar::I16, (-300i16).to_le_bytes().to_vec(), -300.0),
            (Scalar::U32, 70_000u32.to_le_bytes().to_vec(), 70_000.0),
            (Scalar::I32, (-70_000i32).to_le_bytes().to_vec(), -70_000.0),
            (Scalar::U64, 1u64.to_le_bytes().to_vec(), 1.0),
            (Scalar::I64, (-5i64).to_le_bytes().to_vec(), -5.0),
        ];
        for (s, le, want) in cases {
            assert_eq!(le.len(), s.size(), "{s:?}");
            assert_eq!(s.read_f32(&le, Endian::Little), Some(want), "{s:?} LE");
            let be: Vec<u8> = le.iter().rev().copied().collect();
            assert_eq!(s.read_f32(&be, Endian::Big), Some(want), "{s:?} BE");
            assert_eq!(s.read_f32(&le[..le.len() - 1], Endian::Little), None, "{s:?} short");
        }
    }

    #[test]
    fn counts_refuse_negative_and_float_types() {
        assert_eq!(Scalar::U8.read_count(&[3], Endian::Little), Some(3));
        assert_eq!(Scalar::I8.read_count(&[0xff], Endian::Little), None);
        assert_eq!(Scalar::I32.read_count(&(-1i32).to_be_bytes(), Endian::Big), None);
        assert_eq!(Scalar::U32.read_count(&7u32.to_be_bytes(), Endian::Big), Some(7));
        assert_eq!(Scalar::F32.read_count(&[0; 4], Endian::Little), None);
        assert_eq!(Scalar::from_pcd("F", 2), None);
        assert_eq!(Scalar::from_ply("float16"), None);
    }
}
