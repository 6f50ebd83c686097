//! Bounds-checked reading of glTF items, buffer views and accessors.
//!
//! Every read checks the JSON item exists, that the byte range it names lies inside its buffer (with checked
//! arithmetic), and that component types and element types are known, so a malformed file gives a message,
//! never a panic. [`Doc::dense`] turns any accessor (strided, sparse, or without a buffer view) into a
//! tightly packed [`Dense`] copy; [`Dense`] decodes elements to `f32` or integers.

use gltf::json;
use gltf::json::validation::Checked;
use serde::de::DeserializeOwned;
use serde_json::Value;

/// `componentType` values.
pub(crate) const BYTE: u32 = 5120;
pub(crate) const UNSIGNED_BYTE: u32 = 5121;
pub(crate) const SHORT: u32 = 5122;
pub(crate) const UNSIGNED_SHORT: u32 = 5123;
pub(crate) const UNSIGNED_INT: u32 = 5125;
pub(crate) const FLOAT: u32 = 5126;

/// Bytes per component of a `componentType`.
pub(crate) fn component_size(ct: u32) -> Option<usize> {
    match ct {
        BYTE | UNSIGNED_BYTE => Some(1),
        SHORT | UNSIGNED_SHORT => Some(2),
        UNSIGNED_INT | FLOAT => Some(4),
        _ => None,
    }
}

/// Deserialize `json[array][i]` into a typed glTF item.
///
/// Goes through a string because `gltf::json` keeps `extras` as raw JSON, which only string input supports.
pub(crate) fn item<T: DeserializeOwned>(json: &Value, array: &str, i: usize) -> Result<T, String> {
    let v = json
        .get(array)
        .and_then(|a| a.get(i))
        .ok_or_else(|| format!("{array}[{i}] does not exist"))?;
    serde_json::from_str(&v.to_string()).map_err(|e| format!("{array}[{i}] is invalid: {e}"))
}

/// Number of entries of a top-level array (0 when absent).
pub(crate) fn array_len(json: &Value, array: &str) -> usize {
    json.get(array)
        .and_then(Value::as_array)
        .map_or(0, Vec::len)
}

/// A u64 from the file as usize, or an error naming it.
fn to_usize(v: u64, what: &str) -> Result<usize, String> {
    usize::try_from(v).map_err(|_| format!("{what} {v} is too large"))
}

/// The names of the meshopt extensions (data we cannot decode).
pub(crate) const MESHOPT: [&str; 2] = ["EXT_meshopt_compression", "KHR_meshopt_compression"];

/// An accessor's elements, tightly packed (`count * elem` bytes), with the metadata to decode them.
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    /// Number of elements.
    pub count: usize,
    /// Components per element (1 for SCALAR ... 16 for MAT4).
    pub comps: usize,
    /// glTF `componentType`.
    pub component_type: u32,
    /// glTF `type` (`"SCALAR"`, `"VEC3"`, ...).
    pub type_name: &'static str,
    /// Whether integer components are normalized.
    pub normalized: bool,
    /// Bytes per element.
    pub elem: usize,
    /// `count * elem` bytes.
    pub data: Vec<u8>,
}

impl Dense {
    /// Bytes of element `i`.
    pub fn element(&self, i: usize) -> Option<&[u8]> {
        let start = i.checked_mul(self.elem)?;
        self.data.get(start..start.checked_add(self.elem)?)
    }

    /// Component `k` of element `i` as stored (integers converted exactly, no normalization).
    pub fn raw(&self, i: usize, k: usize) -> Option<f64> {
        let size = component_size(self.component_type)?;
        let start = i
            .checked_mul(self.elem)?
            .checked_add(k.checked_mul(size)?)?;
        let b = self.data.get(start..start.checked_add(size)?)?;
        Some(match (self.component_type, b) {
            (BYTE, [x]) => f64::from(*x as i8),
            (UNSIGNED_BYTE, [x]) => f64::from(*x),
            (SHORT, &[x, y]) => f64::from(i16::from_le_bytes([x, y])),
            (UNSIGNED_SHORT, &[x, y]) => f64::from(u16::from_le_bytes([x, y])),
            (UNSIGNED_INT, &[a, b2, c, d]) => f64::from(u32::from_le_bytes([a, b2, c, d])),
            (FLOAT, &[a, b2, c, d]) => f64::from(f32::from_le_bytes([a, b2, c, d])),
            _ => return None,
        })
    }

    /// Component `k` of element `i` as the value a renderer sees (normalized integers mapped to [0,1] / [-1,1]).
    pub fn value(&self, i: usize, k: usize) -> Option<f32> {
        let r = self.raw(i, k)?;
        if !self.normalized {
            return Some(r as f32);
        }
        Some(match self.component_type {
            BYTE => (r / 127.0).max(-1.0),
            UNSIGNED_BYTE => r / 255.0,
            SHORT => (r / 32767.0).max(-1.0),
            UNSIGNED_SHORT => r / 65535.0,
            UNSIGNED_INT => r / 4_294_967_295.0,
            _ => r,
        } as f32)
    }

    /// All elements as `N`-vectors of floats; the accessor must have exactly `N` components.
    pub fn to_f32<const N: usize>(&self) -> Result<Vec<[f32; N]>, String> {
        if self.comps != N {
            return Err(format!(
                "is {} but {N} components are needed",
                self.type_name
            ));
        }
        (0..self.count)
            .map(|i| {
                let mut out = [0.0f32; N];
                for (k, o) in out.iter_mut().enumerate() {
                    *o = self
                        .value(i, k)
                        .ok_or_else(|| format!("element {i} cannot be read"))?;
                }
                Ok(out)
            })
            .collect()
    }

    /// All elements of an unsigned-integer SCALAR accessor (indices).
    pub fn to_u32(&self) -> Result<Vec<u32>, String> {
        if self.comps != 1
            || !matches!(
                self.component_type,
                UNSIGNED_BYTE | UNSIGNED_SHORT | UNSIGNED_INT
            )
        {
            return Err(format!(
                "indices must be unsigned byte/short/int SCALAR, found componentType {} {}",
                self.component_type, self.type_name
            ));
        }
        (0..self.count)
            .map(|i| {
                self.raw(i, 0)
                    .map(|v| v as u32)
                    .ok_or_else(|| format!("index {i} cannot be read"))
            })
            .collect()
    }
}

/// The parsed JSON plus the loaded buffers (each exactly `byteLength` bytes).
pub(crate) struct Doc<'a> {
    /// The whole glTF JSON.
    pub json: &'a Value,
    /// Buffer data, one per `buffers[i]`.
    pub buffers: &'a [Vec<u8>],
}

impl Doc<'_> {
    /// The bytes of buffer view `v` and its byte stride.
    fn view(&self, v: usize) -> Result<(&[u8], Option<usize>), String> {
        if let Some(ext) = self
            .json
            .get("bufferViews")
            .and_then(|a| a.get(v))
            .and_then(|b| b.get("extensions"))
        {
            if let Some(name) = MESHOPT.iter().find(|n| ext.get(**n).is_some()) {
                return Err(format!(
                    "bufferView {v} is meshopt-compressed ({name}), which is not supported: export the file uncompressed"
                ));
            }
        }
        let view: json::buffer::View = item(self.json, "bufferViews", v)?;
        let b = view.buffer.value();
        let data = self
            .buffers
            .get(b)
            .ok_or_else(|| format!("bufferView {v} refers to buffer {b}, which does not exist"))?;
        let off = to_usize(view.byte_offset.map_or(0, |o| o.0), "byteOffset")?;
        let len = to_usize(view.byte_length.0, "byteLength")?;
        let bytes = off
            .checked_add(len)
            .and_then(|end| data.get(off..end))
            .ok_or_else(|| {
                format!(
                    "bufferView {v} (offset {off}, length {len}) runs past the end of buffer {b} ({} bytes)",
                    data.len()
                )
            })?;
        let stride = match view.byte_stride {
            Some(s) if !(4..=252).contains(&s.0) || s.0 % 4 != 0 => {
                return Err(format!("bufferView {v} has invalid byteStride {}", s.0))
            }
            Some(s) => Some(s.0),
            None => None,
        };
        Ok((bytes, stride))
    }

    /// Accessor `a` as a dense copy. `max_bytes` caps the copy (sparse accessors need no backing data).
    pub fn dense(&self, a: usize, max_bytes: usize) -> Result<Dense, String> {
        let acc: json::Accessor = item(self.json, "accessors", a)?;
        let component_type = match acc.component_type {
            Checked::Valid(t) => t.0.as_gl_enum(),
            Checked::Invalid => return Err(format!("accessor {a} has an invalid componentType")),
        };
        let (comps, type_name) = match acc.type_ {
            Checked::Valid(t) => (
                t.multiplicity(),
                match t {
                    json::accessor::Type::Scalar => "SCALAR",
                    json::accessor::Type::Vec2 => "VEC2",
                    json::accessor::Type::Vec3 => "VEC3",
                    json::accessor::Type::Vec4 => "VEC4",
                    json::accessor::Type::Mat2 => "MAT2",
                    json::accessor::Type::Mat3 => "MAT3",
                    json::accessor::Type::Mat4 => "MAT4",
                },
            ),
            Checked::Invalid => return Err(format!("accessor {a} has an invalid type")),
        };
        let size = component_size(component_type)
            .ok_or_else(|| format!("accessor {a} has componentType {component_type}"))?;
        if type_name.starts_with("MAT") && size < 4 {
            return Err(format!(
                "accessor {a}: {type_name} with {size}-byte components (column padding) is not supported"
            ));
        }
        let elem = comps * size;
        let count = to_usize(acc.count.0, "accessor count")?;
        let total = count
            .checked_mul(elem)
            .filter(|&t| t <= max_bytes)
            .ok_or_else(|| format!("accessor {a} ({count} elements) is larger than max_bytes"))?;
        let mut data;
        if let Some(v) = acc.buffer_view {
            let (bytes, stride) = self
                .view(v.value())
                .map_err(|e| format!("accessor {a}: {e}"))?;
            let stride = stride.unwrap_or(elem);
            if stride < elem {
                return Err(format!(
                    "accessor {a}: byteStride {stride} is smaller than its element ({elem} bytes)"
                ));
            }
            let off = to_usize(acc.byte_offset.map_or(0, |o| o.0), "byteOffset")?;
            if count > 0 {
                let end = stride
                    .checked_mul(count - 1)
                    .and_then(|s| s.checked_add(off))
                    .and_then(|s| s.checked_add(elem));
                if end.is_none_or(|e| e > bytes.len()) {
                    return Err(format!(
                        "accessor {a} ({count} x {elem} bytes, stride {stride}, offset {off}) runs past the end of its bufferView ({} bytes)",
                        bytes.len()
                    ));
                }
            }
            if stride == elem {
                data = bytes
                    .get(off..off + total)
                    .map(<[u8]>::to_vec)
                    .unwrap_or_default();
            } else {
                data = Vec::with_capacity(total);
                for i in 0..count {
                    let s = off + i * stride;
                    data.extend_from_slice(bytes.get(s..s + elem).unwrap_or_default());
                }
            }
            if data.len() != total {
                return Err(format!("accessor {a} cannot be read"));
            }
        } else {
            data = vec![0u8; total];
        }
        if let Some(sp) = acc.sparse {
            let n = to_usize(sp.count.0, "sparse count")?;
            if n > count {
                return Err(format!(
                    "accessor {a}: sparse count {n} exceeds count {count}"
                ));
            }
            let ict = match sp.indices.component_type {
                Checked::Valid(t) => t.0.as_gl_enum(),
                Checked::Invalid => return Err(format!("accessor {a}: invalid sparse index type")),
            };
            let isize_ = match ict {
                UNSIGNED_BYTE => 1,
                UNSIGNED_SHORT => 2,
                UNSIGNED_INT => 4,
                _ => return Err(format!("accessor {a}: invalid sparse index type {ict}")),
            };
            let (ib, _) = self
                .view(sp.indices.buffer_view.value())
                .map_err(|e| format!("accessor {a} sparse indices: {e}"))?;
            let (vb, _) = self
                .view(sp.values.buffer_view.value())
                .map_err(|e| format!("accessor {a} sparse values: {e}"))?;
            let ioff = to_usize(sp.indices.byte_offset.0, "byteOffset")?;
            let voff = to_usize(sp.values.byte_offset.0, "byteOffset")?;
            let idx = ib
                .get(ioff..)
                .and_then(|s| s.get(..n.checked_mul(isize_)?))
                .ok_or_else(|| format!("accessor {a}: sparse indices run past their bufferView"))?;
            let vals = vb
                .get(voff..)
                .and_then(|s| s.get(..n.checked_mul(elem)?))
                .ok_or_else(|| format!("accessor {a}: sparse values run past their bufferView"))?;
            for (j, (ic, vc)) in idx
                .chunks_exact(isize_)
                .zip(vals.chunks_exact(elem))
                .enumerate()
            {
                let i = match *ic {
                    [x] => usize::from(x),
                    [x, y] => usize::from(u16::from_le_bytes([x, y])),
                    [x, y, z, w] => to_usize(u64::from(u32::from_le_bytes([x, y, z, w])), "index")?,
                    _ => return Err(format!("accessor {a}: bad sparse index")),
                };
                let dst = i
                    .checked_mul(elem)
                    .and_then(|s| data.get_mut(s..s.checked_add(elem)?))
                    .ok_or_else(|| {
                        format!("accessor {a}: sparse index {j} = {i} is not below count {count}")
                    })?;
                dst.copy_from_slice(vc);
            }
        }
        Ok(Dense {
            count,
            comps,
            component_type,
            type_name,
            normalized: acc.normalized,
            elem,
            data,
        })
    }
}
