//! One `.npy` array (numpy's `lib/format.py`, versions 1.0-3.0): the magic
//! `\x93NUMPY`, the version (2 bytes), the header length (2 bytes in 1.0, 4
//! after), the header (a Python dict literal `{'descr': '<f4',
//! 'fortran_order': False, 'shape': (1906, 165), }`, padded with spaces to a
//! multiple of 64 bytes with the magic), then the values in C order.

use gesture_core::error::InputError;

/// The values of an array, flat in C order.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyData {
    F32(Vec<f32>),
    F64(Vec<f64>),
    I32(Vec<i32>),
    I64(Vec<i64>),
    U8(Vec<u8>),
    Bool(Vec<bool>),
    /// The other integer widths (`i1`, `i2`, `u2`, `u4`, `u8`), kept in
    /// their `descr` for writing back.
    Int {
        values: Vec<i64>,
        descr: String,
    },
    /// A member whose values are not decoded here (object arrays of pickles,
    /// complex numbers, big-endian or Fortran-order arrays): kept byte for
    /// byte so that an archive written back still holds it.
    Raw {
        descr: String,
        member: Vec<u8>,
    },
    /// `U<n>` (UTF-32, `n` characters wide) when `width` counts characters,
    /// `S<n>` (bytes) otherwise; trailing NULs are not part of the strings.
    Str {
        values: Vec<String>,
        width: usize,
        unicode: bool,
    },
}

/// An array: its shape (empty for a 0-d scalar) and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    pub shape: Vec<usize>,
    pub data: NpyData,
}

impl NpyArray {
    /// Number of values (the product of the shape; 1 for a scalar).
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as f64 when they are numbers.
    pub fn to_f64(&self) -> Option<Vec<f64>> {
        Some(match &self.data {
            NpyData::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            NpyData::F64(v) => v.clone(),
            NpyData::I32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            NpyData::I64(v) => v.iter().map(|&x| x as f64).collect(),
            NpyData::U8(v) => v.iter().map(|&x| f64::from(x)).collect(),
            NpyData::Bool(v) => v.iter().map(|&x| f64::from(u8::from(x))).collect(),
            NpyData::Int { values, .. } => values.iter().map(|&x| x as f64).collect(),
            NpyData::Str { .. } | NpyData::Raw { .. } => return None,
        })
    }

    /// The one string of a string array with a single value.
    pub fn as_str(&self) -> Option<&str> {
        match &self.data {
            NpyData::Str { values, .. } if values.len() == 1 => Some(&values[0]),
            _ => None,
        }
    }

    /// numpy's `descr` of the values (`<f4`, `<U9`, ...).
    pub fn descr(&self) -> String {
        match &self.data {
            NpyData::F32(_) => "<f4".into(),
            NpyData::F64(_) => "<f8".into(),
            NpyData::I32(_) => "<i4".into(),
            NpyData::I64(_) => "<i8".into(),
            NpyData::U8(_) => "|u1".into(),
            NpyData::Bool(_) => "|b1".into(),
            NpyData::Int { descr, .. } | NpyData::Raw { descr, .. } => descr.clone(),
            NpyData::Str {
                width,
                unicode: true,
                ..
            } => format!("<U{width}"),
            NpyData::Str { width, .. } => format!("|S{width}"),
        }
    }
}

const MAGIC: &[u8] = b"\x93NUMPY";

/// Parse one `.npy` member. Errors are located at `header`, `descr`,
/// `shape` or `data`.
pub fn parse(bytes: &[u8]) -> Result<NpyArray, InputError> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(InputError::at(
            "header",
            "not an .npy array (no \\x93NUMPY magic)",
        ));
    }
    let (header_len, start) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() < 12 => return Err(InputError::at("header", "truncated")),
        2 | 3 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => {
            return Err(InputError::at(
                "header",
                format!("unsupported .npy version {v}"),
            ));
        }
    };
    let header = bytes
        .get(start..start + header_len)
        .ok_or_else(|| InputError::at("header", "truncated"))?;
    let header = std::str::from_utf8(header)
        .map_err(|_| InputError::at("header", "not text"))?
        .trim();
    let descr = dict_value(header, "descr")?;
    let descr = descr.trim_matches(['\'', '"']);
    let shape = parse_shape(dict_value(header, "shape")?)?;
    let raw = |shape: Vec<usize>| NpyArray {
        shape,
        data: NpyData::Raw {
            descr: descr.to_string(),
            member: bytes.to_vec(),
        },
    };
    if dict_value(header, "fortran_order")? != "False" {
        return Ok(raw(shape));
    }
    let count = shape
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or_else(|| InputError::at("shape", format!("{shape:?} is too large")))?;
    let body = &bytes[start + header_len..];
    match parse_data(descr, body, count)? {
        Some(data) => Ok(NpyArray { shape, data }),
        None => Ok(raw(shape)),
    }
}

/// The text of `key`'s value in the header dict (up to the next top-level `,`).
fn dict_value<'a>(header: &'a str, key: &str) -> Result<&'a str, InputError> {
    let missing = || InputError::at("header", format!("no '{key}' in {header}"));
    let at = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))
        .ok_or_else(missing)?;
    let rest = header[at + key.len() + 2..].trim_start();
    let rest = rest.strip_prefix(':').ok_or_else(missing)?.trim_start();
    let mut depth = 0usize;
    for (i, c) in rest.char_indices() {
        match c {
            '(' => depth += 1,
            ')' if depth > 0 => depth -= 1,
            ',' | '}' if depth == 0 => return Ok(rest[..i].trim()),
            _ => {}
        }
    }
    Err(missing())
}

fn parse_shape(text: &str) -> Result<Vec<usize>, InputError> {
    let bad = || InputError::at("shape", format!("`{text}` is not a tuple of sizes"));
    let inner = text
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or_else(bad)?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('L').parse::<usize>().map_err(|_| bad()))
        .collect()
}

/// The values of a member of dtype `descr`; None for a dtype not decoded
/// here (the member is then kept raw).
fn parse_data(descr: &str, body: &[u8], count: usize) -> Result<Option<NpyData>, InputError> {
    let (Some(order), Some(kind)) = (descr.get(..1), descr.get(1..2)) else {
        return Ok(None);
    };
    let Some(size) = descr.get(2..).and_then(|s| s.parse::<usize>().ok()) else {
        return Ok(None);
    };
    if !matches!(order, "<" | "|" | "=") {
        return Ok(None);
    }
    let item = match (kind, size) {
        ("f", 4 | 8) | ("i", 1 | 2 | 4 | 8) | ("u", 1 | 2 | 4 | 8) | ("b", 1) | ("S", _) => size,
        ("U", _) => size
            .checked_mul(4)
            .ok_or_else(|| InputError::at("descr", format!("`{descr}` is too wide")))?,
        _ => return Ok(None),
    };
    let need = count
        .checked_mul(item)
        .ok_or_else(|| InputError::at("shape", "too large"))?;
    let body = body.get(..need).ok_or_else(|| {
        InputError::at(
            "data",
            format!(
                "truncated: {count} values of `{descr}` need {need} bytes, {} here",
                body.len()
            ),
        )
    })?;
    let chunks = body.chunks_exact(item.max(1));
    let int =
        |chunks: std::slice::ChunksExact<'_, u8>, signed: bool| -> Result<NpyData, InputError> {
            let values = chunks
                .map(|c| {
                    let mut b = [0u8; 8];
                    b[..c.len()].copy_from_slice(c);
                    if signed && c[c.len() - 1] & 0x80 != 0 {
                        b[c.len()..].fill(0xff);
                    }
                    let v = u64::from_le_bytes(b);
                    if signed {
                        Ok(v as i64)
                    } else {
                        i64::try_from(v)
                            .map_err(|_| InputError::at("data", format!("{v} is too large")))
                    }
                })
                .collect::<Result<_, _>>()?;
            Ok(NpyData::Int {
                values,
                descr: descr.to_string(),
            })
        };
    Ok(Some(match (kind, size) {
        ("f", 4) => NpyData::F32(
            chunks
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        ),
        ("f", 8) => NpyData::F64(
            chunks
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        ),
        ("i", 4) => NpyData::I32(
            chunks
                .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        ),
        ("i", 8) => NpyData::I64(
            chunks
                .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        ),
        ("u", 1) => NpyData::U8(body.to_vec()),
        ("i", _) => int(chunks, true)?,
        ("u", _) => int(chunks, false)?,
        ("b", 1) => NpyData::Bool(body.iter().map(|&b| b != 0).collect()),
        ("U", _) => NpyData::Str {
            values: chunks
                .map(|c| {
                    c.chunks_exact(4)
                        .map(|u| u32::from_le_bytes(u.try_into().unwrap()))
                        .take_while(|&u| u != 0)
                        .map(|u| char::from_u32(u).unwrap_or('\u{fffd}'))
                        .collect()
                })
                .collect(),
            width: size,
            unicode: true,
        },
        ("S", _) => NpyData::Str {
            values: chunks
                .map(|c| {
                    let end = c.iter().position(|&b| b == 0).unwrap_or(c.len());
                    String::from_utf8_lossy(&c[..end]).into_owned()
                })
                .collect(),
            width: size,
            unicode: false,
        },
        _ => return Ok(None),
    }))
}

/// The `.npy` bytes of `a` (version 1.0, C order).
pub fn to_bytes(a: &NpyArray) -> Vec<u8> {
    if let NpyData::Raw { member, .. } = &a.data {
        return member.clone();
    }
    let shape = match a.shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", a.shape[0]),
        _ => format!(
            "({})",
            a.shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
        a.descr()
    );
    // Pad with spaces and a newline to a multiple of 64 with the 10-byte prefix.
    let total = (10 + header.len() + 1).div_ceil(64) * 64;
    header.push_str(&" ".repeat(total - 10 - header.len() - 1));
    header.push('\n');
    let mut out = Vec::with_capacity(total + a.len() * 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    match &a.data {
        NpyData::F32(v) => v
            .iter()
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        NpyData::F64(v) => v
            .iter()
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        NpyData::I32(v) => v
            .iter()
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        NpyData::I64(v) => v
            .iter()
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        NpyData::U8(v) => out.extend_from_slice(v),
        NpyData::Bool(v) => out.extend(v.iter().map(|&b| u8::from(b))),
        NpyData::Int { values, descr } => {
            let width = descr
                .get(2..)
                .and_then(|w| w.parse().ok())
                .unwrap_or(8)
                .min(8);
            values
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes()[..width]));
        }
        NpyData::Raw { .. } => {}
        NpyData::Str {
            values,
            width,
            unicode,
        } => {
            for s in values {
                if *unicode {
                    let mut chars: Vec<u32> = s.chars().map(u32::from).collect();
                    chars.resize(*width, 0);
                    chars
                        .iter()
                        .for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
                } else {
                    let mut b = s.as_bytes().to_vec();
                    b.resize(*width, 0);
                    out.extend_from_slice(&b);
                }
            }
        }
    }
    out
}
