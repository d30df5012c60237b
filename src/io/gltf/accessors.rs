//! Accessors: their layouts checked against their buffer views, and their elements read
//! (sparse ones too) as `f64` components.

use super::error::{bad, quoted, R};
use super::json::{check_name, Obj};
use super::parsed::Parsed;

/// How an accessor's elements lie in memory: component type and size, rows and columns.
#[derive(Clone, Copy, Debug)]
pub(super) struct Layout {
    pub(super) comp_type: u64,
    pub(super) comp_size: u64,
    pub(super) rows: u64,
    pub(super) cols: u64,
}

impl Layout {
    pub(super) fn new(comp_type: u64, ty: &str) -> Option<Layout> {
        let comp_size = match comp_type {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            5125 | 5126 => 4,
            _ => return None,
        };
        let (rows, cols) = match ty {
            "SCALAR" => (1, 1),
            "VEC2" => (2, 1),
            "VEC3" => (3, 1),
            "VEC4" => (4, 1),
            "MAT2" => (2, 2),
            "MAT3" => (3, 3),
            "MAT4" => (4, 4),
            _ => return None,
        };
        Some(Layout {
            comp_type,
            comp_size,
            rows,
            cols,
        })
    }
    pub(super) fn comps(&self) -> u64 {
        self.rows * self.cols
    }
    pub(super) fn is_matrix(&self) -> bool {
        self.cols > 1
    }
    /// Bytes between matrix columns (columns start on 4-byte boundaries).
    pub(super) fn col_stride(&self) -> u64 {
        let c = self.rows * self.comp_size;
        if self.is_matrix() {
            c.div_ceil(4) * 4
        } else {
            c
        }
    }
    pub(super) fn elem_size(&self) -> u64 {
        self.col_stride() * self.cols
    }
    /// Bytes the last element occupies (without the padding after its last column).
    pub(super) fn last_elem_len(&self) -> u64 {
        (self.cols - 1) * self.col_stride() + self.rows * self.comp_size
    }
}

/// An accessor's sparse overrides: where their indices and values are.
pub(super) struct SparseInfo {
    pub(super) count: u64,
    pub(super) idx_view: usize,
    pub(super) idx_offset: u64,
    pub(super) idx_type: u64,
    pub(super) val_view: usize,
    pub(super) val_offset: u64,
}

/// An accessor, checked against its buffer view (`layout`: `None` for an unknown type).
pub(super) struct AccessorInfo {
    pub(super) layout: Option<Layout>,
    pub(super) type_desc: String,
    pub(super) normalized: bool,
    pub(super) view: Option<usize>,
    pub(super) offset: u64,
    pub(super) count: u64,
    pub(super) sparse: Option<SparseInfo>,
}

impl Parsed<'_> {
    pub(super) fn parse_accessors(&mut self, objs: &[Obj<'_>]) -> R<()> {
        for a in objs {
            check_name(a)?;
            let what = &a.what;
            let comp_type = a.req_uint("componentType")?;
            let ty = a
                .string("type")?
                .ok_or_else(|| bad(format!("{what}: type is missing")))?;
            let count = a.req_uint("count")?;
            if count == 0 {
                return Err(bad(format!("{what}: count must be at least 1")));
            }
            let layout = Layout::new(comp_type, ty);
            if layout.is_none() {
                self.warnings.push(format!(
                    "{what}: unknown type {} / componentType {comp_type}; it cannot be read",
                    quoted(ty)
                ));
            }
            let normalized = a.boolean("normalized")?.unwrap_or(false);
            if normalized && matches!(comp_type, 5125 | 5126) {
                return Err(bad(format!(
                    "{what}: normalized is only allowed for 8- and 16-bit integer components"
                )));
            }
            let view = a.index("bufferView", self.views.len(), "bufferView")?;
            let offset = a.uint("byteOffset")?;
            if offset.is_some() && view.is_none() {
                return Err(bad(format!(
                    "{what}: byteOffset is given without a bufferView"
                )));
            }
            let offset = offset.unwrap_or(0);
            if let (Some(v), Some(l)) = (view, layout) {
                let vi = &self.views[v];
                if offset % l.comp_size != 0 {
                    return Err(bad(format!(
                        "{what}: byteOffset {offset} is not a multiple of the component size {}",
                        l.comp_size
                    )));
                }
                if (vi.offset + offset) % l.comp_size != 0 {
                    return Err(bad(format!(
                        "{what}: total offset {} (bufferView {v} + accessor) is not a multiple of the component size {}",
                        vi.offset + offset,
                        l.comp_size
                    )));
                }
                if l.is_matrix() && offset % 4 != 0 {
                    return Err(bad(format!(
                        "{what}: byteOffset {offset} of a matrix accessor is not a multiple of 4"
                    )));
                }
                let stride = vi.stride.unwrap_or(l.elem_size());
                if stride < l.elem_size() {
                    return Err(bad(format!(
                        "{what}: byteStride {stride} of bufferView {v} is smaller than one element ({} bytes)",
                        l.elem_size()
                    )));
                }
                let need = u128::from(offset)
                    + u128::from(stride) * u128::from(count - 1)
                    + u128::from(l.last_elem_len());
                if need > u128::from(vi.length) {
                    return Err(bad(format!(
                        "{what}: {count} elements need {need} bytes of bufferView {v}, which has {}",
                        vi.length
                    )));
                }
            }
            let sparse = match a.object("sparse")? {
                None => None,
                Some(s) => Some(self.parse_sparse(&s, count, layout)?),
            };
            self.accessors.push(AccessorInfo {
                layout,
                type_desc: format!("{ty}/{comp_type}"),
                normalized,
                view,
                offset,
                count,
                sparse,
            });
        }
        Ok(())
    }

    pub(super) fn parse_sparse(
        &self,
        s: &Obj<'_>,
        count: u64,
        layout: Option<Layout>,
    ) -> R<SparseInfo> {
        let what = &s.what;
        let scount = s.req_uint("count")?;
        if scount == 0 || scount > count {
            return Err(bad(format!(
                "{what}: count {scount} is outside 1..={count} (the accessor's count)"
            )));
        }
        let idx = s
            .object("indices")?
            .ok_or_else(|| bad(format!("{what}: indices is missing")))?;
        let val = s
            .object("values")?
            .ok_or_else(|| bad(format!("{what}: values is missing")))?;
        let idx_view = idx.req_index("bufferView", self.views.len(), "bufferView")?;
        let idx_offset = idx.uint("byteOffset")?.unwrap_or(0);
        let idx_type = idx.req_uint("componentType")?;
        let isz = match idx_type {
            5121 => 1,
            5123 => 2,
            5125 => 4,
            t => {
                return Err(bad(format!(
                    "{what}: indices componentType {t} is not 5121, 5123 or 5125"
                )))
            }
        };
        let val_view = val.req_index("bufferView", self.views.len(), "bufferView")?;
        let val_offset = val.uint("byteOffset")?.unwrap_or(0);
        let elem = layout.map(|l| (l.elem_size(), l.comp_size));
        for (part, v, off, sizes) in [
            ("indices", idx_view, idx_offset, Some((isz, isz))),
            ("values", val_view, val_offset, elem),
        ] {
            let vi = &self.views[v];
            if vi.stride.is_some() {
                return Err(bad(format!(
                    "{what}: {part} bufferView {v} must not have byteStride"
                )));
            }
            if let Some((esz, csz)) = sizes {
                if off % csz != 0 || (vi.offset + off) % csz != 0 {
                    return Err(bad(format!(
                        "{what}: {part} offset is not a multiple of the component size {csz}"
                    )));
                }
                let need = u128::from(off) + u128::from(esz) * u128::from(scount);
                if need > u128::from(vi.length) {
                    return Err(bad(format!(
                        "{what}: {part} need {need} bytes of bufferView {v}, which has {}",
                        vi.length
                    )));
                }
            }
        }
        Ok(SparseInfo {
            count: scount,
            idx_view,
            idx_offset,
            idx_type,
            val_view,
            val_offset,
        })
    }

    pub(super) fn buffer_data(&self, view: usize, ctx: &str) -> R<(&[u8], u64)> {
        let vi = &self.views[view];
        let b = &self.buffers[vi.buffer];
        match &b.data {
            Some(d) => Ok((d.as_slice(), vi.offset)),
            None => Err(bad(format!(
                "{ctx}: the data is in buffer {}, which is not available ({})",
                vi.buffer, b.unavailable
            ))),
        }
    }

    pub(super) fn view_available(&self, view: usize) -> bool {
        self.buffers[self.views[view].buffer].data.is_some()
    }

    /// The sparse overrides of accessor `a`: (element index, components), indices checked.
    pub(super) fn read_sparse(&self, a: usize, ctx: &str) -> R<Vec<(u64, Vec<f64>)>> {
        let acc = &self.accessors[a];
        let Some(sp) = &acc.sparse else {
            return Ok(Vec::new());
        };
        let l = acc
            .layout
            .ok_or_else(|| bad(format!("{ctx}: accessor {a} has an unknown type")))?;
        let (idata, ibase) = self.buffer_data(sp.idx_view, ctx)?;
        let (vdata, vbase) = self.buffer_data(sp.val_view, ctx)?;
        let isz = match sp.idx_type {
            5121 => 1,
            5123 => 2,
            _ => 4,
        };
        let mut out = Vec::new();
        let mut prev: Option<u64> = None;
        for k in 0..sp.count {
            let pos = ibase + sp.idx_offset + k * isz;
            let idx = read_comp(idata, pos, sp.idx_type)
                .ok_or_else(|| bad(format!("{ctx}: sparse index {k} lies outside its buffer")))?
                as u64;
            if idx >= acc.count || prev.is_some_and(|p| idx <= p) {
                return Err(bad(format!(
                    "{ctx}: accessor {a}: sparse index {k} = {idx} is out of range or not increasing"
                )));
            }
            prev = Some(idx);
            let mut vals = Vec::with_capacity(l.comps() as usize);
            let ebase = vbase + sp.val_offset + k * l.elem_size();
            for c in 0..l.cols {
                for r in 0..l.rows {
                    let pos = ebase + c * l.col_stride() + r * l.comp_size;
                    vals.push(read_comp(vdata, pos, l.comp_type).ok_or_else(|| {
                        bad(format!("{ctx}: sparse value {k} lies outside its buffer"))
                    })?);
                }
            }
            out.push((idx, vals));
        }
        Ok(out)
    }

    /// The first `n` elements of accessor `a` (raw component values, column-major).
    pub(super) fn read_elements(&self, a: usize, n: usize, ctx: &str) -> R<Vec<Vec<f64>>> {
        let acc = &self.accessors[a];
        let l = acc
            .layout
            .ok_or_else(|| bad(format!("{ctx}: accessor {a} has an unknown type")))?;
        let n = n.min(usize::try_from(acc.count).unwrap_or(usize::MAX));
        let comps = l.comps() as usize;
        let mut out = vec![vec![0.0; comps]; n];
        if let Some(v) = acc.view {
            let (data, vbase) = self.buffer_data(v, ctx)?;
            let stride = self.views[v].stride.unwrap_or(l.elem_size());
            for (e, elem) in out.iter_mut().enumerate() {
                let ebase = vbase + acc.offset + e as u64 * stride;
                for c in 0..l.cols {
                    for r in 0..l.rows {
                        let pos = ebase + c * l.col_stride() + r * l.comp_size;
                        elem[(c * l.rows + r) as usize] = read_comp(data, pos, l.comp_type)
                            .ok_or_else(|| {
                                bad(format!("{ctx}: element {e} lies outside its buffer"))
                            })?;
                    }
                }
            }
        }
        for (idx, vals) in self.read_sparse(a, ctx)? {
            if let Some(slot) = usize::try_from(idx).ok().and_then(|i| out.get_mut(i)) {
                *slot = vals;
            }
        }
        Ok(out)
    }
}
pub(super) fn read_comp(data: &[u8], pos: u64, comp_type: u64) -> Option<f64> {
    let pos = usize::try_from(pos).ok()?;
    let size = match comp_type {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        _ => 4,
    };
    let b = data.get(pos..pos.checked_add(size)?)?;
    Some(match comp_type {
        5120 => f64::from(b[0] as i8),
        5121 => f64::from(b[0]),
        5122 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        5123 => f64::from(u16::from_le_bytes([b[0], b[1]])),
        5125 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    })
}
