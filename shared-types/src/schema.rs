//! Layout descriptions of the sample types, and a decoder that turns raw sample bytes into JSON.
//!
//! The recorder stores samples bit-exact, as the `#[repr(C)]` bytes that crossed shared memory,
//! and writes each type's [`TypeDesc`] as the MCAP schema, so a replay tool in any language can
//! decode them: every field has its name, byte offset and primitive type (little-endian). The same
//! decoder serves `cairn echo`, so the schema is exercised every time someone looks at a channel.
//!
//! Descriptions are built by [`describe_struct!`](crate::describe_struct) from the field list;
//! `offset_of!` ties each name to the real field, and a test checks that the described fields
//! cover every byte of each type (bytemuck's `Pod` derive already forbids padding).

use serde::Serialize;
use serde_json::{Map, Value};

/// The layout of one type.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TypeDesc {
    /// A little-endian primitive: `u8 u16 u32 u64 i32 i64 f32 f64`.
    Prim {
        /// Primitive name.
        name: &'static str,
        /// Size in bytes.
        size: usize,
    },
    /// A fixed-capacity array.
    Array {
        /// Element layout.
        elem: Box<TypeDesc>,
        /// Capacity (elements stored).
        count: usize,
        /// Sibling field holding the number of valid elements, if bounded by one.
        len_field: Option<&'static str>,
    },
    /// A NUL-terminated UTF-8 text field of fixed capacity.
    Text {
        /// Capacity in bytes.
        capacity: usize,
    },
    /// A `#[repr(C)]` struct.
    Struct(StructDesc),
}

/// The layout of a `#[repr(C)]` struct.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StructDesc {
    /// Rust type name.
    pub name: &'static str,
    /// `size_of` in bytes.
    pub size: usize,
    /// `align_of` in bytes.
    pub align: usize,
    /// Fields in declaration order.
    pub fields: Vec<FieldDesc>,
}

/// One field of a struct.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldDesc {
    /// Field name.
    pub name: &'static str,
    /// Byte offset within the struct.
    pub offset: usize,
    /// Field layout.
    #[serde(rename = "type")]
    pub ty: TypeDesc,
}

impl TypeDesc {
    /// Size in bytes of a value of this layout.
    pub fn size(&self) -> usize {
        match self {
            TypeDesc::Prim { size, .. } => *size,
            TypeDesc::Array { elem, count, .. } => elem.size() * count,
            TypeDesc::Text { capacity } => *capacity,
            TypeDesc::Struct(s) => s.size,
        }
    }

    /// Sum of the sizes of all primitive leaves: equals [`size`](Self::size) exactly when the
    /// description leaves no byte undescribed.
    pub fn described_bytes(&self) -> usize {
        match self {
            TypeDesc::Prim { size, .. } => *size,
            TypeDesc::Array { elem, count, .. } => elem.described_bytes() * count,
            TypeDesc::Text { capacity } => *capacity,
            TypeDesc::Struct(s) => s.fields.iter().map(|f| f.ty.described_bytes()).sum(),
        }
    }

    /// Marks an array as bounded by the sibling length field `len_field`.
    pub fn bounded_by(self, len_field: &'static str) -> Self {
        match self {
            TypeDesc::Array { elem, count, .. } => TypeDesc::Array { elem, count, len_field: Some(len_field) },
            other => other,
        }
    }

    /// Reinterprets a byte array as text (`kind` is the annotation that asked for it).
    pub fn as_text(self, _kind: &'static str) -> Self {
        TypeDesc::Text { capacity: self.size() }
    }
}

/// A type whose layout can be described.
pub trait Describe {
    /// The layout of `Self`.
    fn describe() -> TypeDesc;
}

macro_rules! prim {
    ($($t:ty),*) => {$(
        impl Describe for $t {
            fn describe() -> TypeDesc {
                TypeDesc::Prim { name: stringify!($t), size: core::mem::size_of::<$t>() }
            }
        }
    )*};
}
prim!(u8, u16, u32, u64, i32, i64, f32, f64);

impl<T: Describe, const N: usize> Describe for [T; N] {
    fn describe() -> TypeDesc {
        TypeDesc::Array { elem: Box::new(T::describe()), count: N, len_field: None }
    }
}

/// The layout of the type `T` behind a raw field pointer (lets the macro infer field types).
#[doc(hidden)]
pub fn describe_pointee<T: Describe>(_: *const T) -> TypeDesc {
    T::describe()
}

/// Implements [`Describe`] for a `#[repr(C)]` struct from its field list. A field written
/// `points [len]` is an array bounded by the field `len`; `name (text)` is a text field.
#[macro_export]
macro_rules! describe_struct {
    ($ty:ident { $($field:ident $([$len:ident])? $(($text:ident))?),* $(,)? }) => {
        impl $crate::schema::Describe for $ty {
            fn describe() -> $crate::schema::TypeDesc {
                let uninit = core::mem::MaybeUninit::<$ty>::uninit();
                let base = uninit.as_ptr();
                $crate::schema::TypeDesc::Struct($crate::schema::StructDesc {
                    name: stringify!($ty),
                    size: core::mem::size_of::<$ty>(),
                    align: core::mem::align_of::<$ty>(),
                    fields: vec![$(
                        $crate::schema::FieldDesc {
                            name: stringify!($field),
                            offset: core::mem::offset_of!($ty, $field),
                            // SAFETY: only the address of the field is taken, never read.
                            ty: $crate::schema::describe_pointee(unsafe { core::ptr::addr_of!((*base).$field) })
                                $(.bounded_by(stringify!($len)))?
                                $(.as_text(stringify!($text)))?,
                        }
                    ),*],
                })
            }
        }
    };
}

/// Raw bytes did not match a layout.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SampleDecodeError {
    /// The buffer is shorter than the layout.
    #[error("sample is {got} bytes, the layout `{type_name}` needs {need}")]
    TooShort {
        /// Name of the layout.
        type_name: String,
        /// Bytes needed.
        need: usize,
        /// Bytes given.
        got: usize,
    },
}

/// Decodes `bytes` laid out as `desc` into JSON. Arrays bounded by a length field are cut to
/// that length (clamped to capacity); text fields become strings.
pub fn decode_json(desc: &TypeDesc, bytes: &[u8]) -> Result<Value, SampleDecodeError> {
    if bytes.len() < desc.size() {
        let type_name = match desc {
            TypeDesc::Struct(s) => s.name.to_string(),
            _ => "value".to_string(),
        };
        return Err(SampleDecodeError::TooShort { type_name, need: desc.size(), got: bytes.len() });
    }
    Ok(decode(desc, bytes, None))
}

fn decode(desc: &TypeDesc, bytes: &[u8], len: Option<usize>) -> Value {
    match desc {
        TypeDesc::Prim { name, .. } => decode_prim(name, bytes),
        TypeDesc::Text { capacity } => {
            let raw = &bytes[..*capacity];
            let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
            Value::String(String::from_utf8_lossy(&raw[..end]).into_owned())
        }
        TypeDesc::Array { elem, count, .. } => {
            let n = len.unwrap_or(*count).min(*count);
            let step = elem.size();
            Value::Array((0..n).map(|i| decode(elem, &bytes[i * step..], None)).collect())
        }
        TypeDesc::Struct(s) => {
            let mut map = Map::new();
            for f in &s.fields {
                let len = match &f.ty {
                    TypeDesc::Array { len_field: Some(lf), .. } => {
                        map.get(*lf).and_then(Value::as_u64).map(|v| v as usize)
                    }
                    _ => None,
                };
                map.insert(f.name.to_string(), decode(&f.ty, &bytes[f.offset..], len));
            }
            Value::Object(map)
        }
    }
}

fn decode_prim(name: &str, b: &[u8]) -> Value {
    fn arr<const N: usize>(b: &[u8]) -> [u8; N] {
        let mut a = [0u8; N];
        a.copy_from_slice(&b[..N]);
        a
    }
    match name {
        "u8" => Value::from(b[0]),
        "u16" => Value::from(u16::from_le_bytes(arr(b))),
        "u32" => Value::from(u32::from_le_bytes(arr(b))),
        "u64" => Value::from(u64::from_le_bytes(arr(b))),
        "i32" => Value::from(i32::from_le_bytes(arr(b))),
        "i64" => Value::from(i64::from_le_bytes(arr(b))),
        "f32" => finite_or_text(f64::from(f32::from_le_bytes(arr(b)))),
        "f64" => finite_or_text(f64::from_le_bytes(arr(b))),
        other => Value::String(format!("<unknown primitive {other}>")),
    }
}

/// JSON has no NaN or infinity: such values are shown as strings so they are not hidden.
fn finite_or_text(v: f64) -> Value {
    serde_json::Number::from_f64(v).map(Value::Number).unwrap_or_else(|| Value::String(v.to_string()))
}
