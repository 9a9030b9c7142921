//! Reader for legacy VTK files (`# vtk DataFile Version 2.0` to `5.1`) holding an
//! `UNSTRUCTURED_GRID`, in ASCII or big-endian BINARY (as Gmsh, SOFA and VTK write it).
//!
//! Only tetrahedra are kept: `VTK_TETRA` (type 10) or `VTK_QUADRATIC_TETRA` (type 24, 10
//! points, corners then mid-edge nodes in [`super::EDGES`] order, which is VTK's); every other
//! cell is counted in [`RawMesh::skipped_cells`]. A file must hold tetrahedra of one order
//! only. Versions before 5 store cells as `CELLS n size` with a point count
//! before each cell; version 5.x stores `OFFSETS` and `CONNECTIVITY` arrays. `FIELD` and
//! `METADATA` blocks before the cells are stepped over, and reading stops once `POINTS`, `CELLS`
//! and `CELL_TYPES` are in, so `POINT_DATA`, `CELL_DATA` and anything later are ignored. The
//! input is untrusted: counts are checked against the remaining bytes before any allocation, and
//! every failure is an [`Error::MeshParse`] with the line (ASCII) or byte offset (binary).

use super::RawMesh;
use crate::error::{Error, Result};
use std::path::Path;

/// VTK cell type of the linear tetrahedron.
const VTK_TETRA: i64 = 10;
/// VTK cell type of the 10-node tetrahedron.
const VTK_QUADRATIC_TETRA: i64 = 24;

/// Parse a legacy VTK file held in `bytes`; `file` is only used in error messages.
///
/// Points may be `float`, `double` or any integer type; cell ids must lie in `0..n_points`.
///
/// Errors: anything that is not such a file, a version outside 2.0–5.x, a dataset other than
/// `UNSTRUCTURED_GRID`, truncation, counts that do not match the data, non-finite points, a
/// `VTK_TETRA` cell with other than 4 points (`VTK_QUADRATIC_TETRA`: 10) or referencing a missing
/// point (the error names the 0-based cell id), missing `POINTS`, `CELLS` or `CELL_TYPES`, and
/// ([`Error::Mesh`]) a file holding both linear and quadratic tetrahedra.
pub fn read_vtk(bytes: &[u8], file: Option<&Path>) -> Result<RawMesh> {
    let mut r = Reader::new(bytes, file);
    let version_major = r.header()?;
    r.dataset()?;
    let mut points: Option<Vec<[f64; 3]>> = None;
    let mut cells: Option<Cells> = None;
    let mut types: Option<Vec<i64>> = None;
    while points.is_none() || cells.is_none() || types.is_none() {
        let Some(keyword) = r.token() else { break };
        let at = r.here();
        if is(keyword, "POINTS") && points.is_none() {
            points = Some(r.points()?);
        } else if is(keyword, "CELLS") && cells.is_none() {
            cells = Some(if version_major >= 5 {
                r.cells_offsets()?
            } else {
                r.cells_classic()?
            });
        } else if is(keyword, "CELL_TYPES") && types.is_none() {
            types = Some(r.cell_types()?);
        } else if is(keyword, "FIELD") {
            r.skip_field()?;
        } else if is(keyword, "METADATA") {
            r.skip_metadata()?;
        } else if is(keyword, "POINT_DATA") || is(keyword, "CELL_DATA") {
            break;
        } else {
            return Err(r.err_at(
                at,
                format!(
                    "unexpected `{}`: expected POINTS, CELLS or CELL_TYPES (each once)",
                    quote(keyword)
                ),
            ));
        }
    }
    let missing = |what: &str| r.err(format!("the file has no {what} section"));
    let nodes = points.ok_or_else(|| missing("POINTS"))?;
    let cells = cells.ok_or_else(|| missing("CELLS"))?;
    let types = types.ok_or_else(|| missing("CELL_TYPES"))?;
    let mesh = r.assemble(nodes, cells, types)?;
    log::debug!(
        "read vtk: {} points, {} tetrahedra ({}), {} other cells skipped",
        mesh.nodes.len(),
        mesh.tets.len(),
        if mesh.edge_nodes.is_empty() {
            "linear"
        } else {
            "quadratic"
        },
        mesh.skipped_cells
    );
    Ok(mesh)
}

/// Cells as offsets into a connectivity array; cell `i` is `conn[offsets[i]..offsets[i + 1]]`.
/// Validated: `offsets` starts at 0, never decreases and ends at `conn.len()`.
struct Cells {
    offsets: Vec<usize>,
    conn: Vec<i64>,
    /// Where the `CELLS` keyword was, for errors found when cells meet their types.
    at: Pos,
}

/// A data type name of a legacy VTK array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &[u8]) -> Option<Scalar> {
        use Scalar::*;
        const NAMES: [(&str, Scalar); 20] = [
            ("unsigned_char", U8),
            ("char", I8),
            ("unsigned_short", U16),
            ("short", I16),
            ("unsigned_int", U32),
            ("int", I32),
            // `long` is written with the writer's sizeof(long); 8 bytes on LP64 systems.
            ("unsigned_long", U64),
            ("long", I64),
            ("float", F32),
            ("double", F64),
            ("vtktypeuint8", U8),
            ("vtktypeint8", I8),
            ("vtktypeuint16", U16),
            ("vtktypeint16", I16),
            ("vtktypeuint32", U32),
            ("vtktypeint32", I32),
            ("vtktypeuint64", U64),
            ("vtktypeint64", I64),
            ("vtktypefloat32", F32),
            ("vtktypefloat64", F64),
        ];
        NAMES
            .iter()
            .find(|(n, _)| is(name, n))
            .map(|&(_, scalar)| scalar)
    }

    fn size(self) -> usize {
        use Scalar::*;
        match self {
            U8 | I8 => 1,
            U16 | I16 => 2,
            U32 | I32 | F32 => 4,
            U64 | I64 | F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Decode one big-endian value of this type (`b` has exactly `size()` bytes).
    fn decode_i64(self, b: &[u8]) -> Option<i64> {
        use Scalar::*;
        Some(match self {
            U8 => i64::from(u8::from_be_bytes(array(b))),
            I8 => i64::from(i8::from_be_bytes(array(b))),
            U16 => i64::from(u16::from_be_bytes(array(b))),
            I16 => i64::from(i16::from_be_bytes(array(b))),
            U32 => i64::from(u32::from_be_bytes(array(b))),
            I32 => i64::from(i32::from_be_bytes(array(b))),
            U64 => i64::try_from(u64::from_be_bytes(array(b))).ok()?,
            I64 => i64::from_be_bytes(array(b)),
            F32 | F64 => return None,
        })
    }

    fn decode_f64(self, b: &[u8]) -> f64 {
        match self {
            Scalar::F32 => f64::from(f32::from_be_bytes(array(b))),
            Scalar::F64 => f64::from_be_bytes(array(b)),
            Scalar::U64 => u64::from_be_bytes(array(b)) as f64,
            int => int.decode_i64(b).map_or(f64::NAN, |v| v as f64),
        }
    }
}

/// A position in the input: line (ASCII) and byte offset.
#[derive(Debug, Clone, Copy)]
struct Pos {
    line: usize,
    offset: usize,
}

/// A cursor over the file that tracks lines, for error messages.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// 1-based line of `pos` (counted through text; meaningless inside binary data).
    line: usize,
    /// Start of the last token or block read.
    last: Pos,
    file: Option<&'a Path>,
    binary: bool,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8], file: Option<&'a Path>) -> Self {
        Reader {
            bytes,
            pos: 0,
            line: 1,
            last: Pos { line: 1, offset: 0 },
            file,
            binary: false,
        }
    }

    fn here(&self) -> Pos {
        self.last
    }

    fn err(&self, message: impl std::fmt::Display) -> Error {
        self.err_at(self.last, message)
    }

    /// A parse error at `at`: the line in ASCII files, the byte offset in binary ones.
    fn err_at(&self, at: Pos, message: impl std::fmt::Display) -> Error {
        let file = self.file.map(Path::to_path_buf);
        if self.binary {
            let message = format!("{message} (at byte offset {})", at.offset);
            Error::mesh_parse(file, None, message)
        } else {
            Error::mesh_parse(file, Some(at.line), message.to_string())
        }
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }

    fn mark(&mut self) {
        self.last = Pos {
            line: self.line,
            offset: self.pos,
        };
    }

    /// The next line without its `\n` or `\r\n`, or `None` at the end of the input.
    fn raw_line(&mut self) -> Option<&'a [u8]> {
        self.mark();
        let rest = self.bytes.get(self.pos..).filter(|r| !r.is_empty())?;
        let (line, consumed) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => (rest.get(..n).unwrap_or_default(), n.saturating_add(1)),
            None => (rest, rest.len()),
        };
        self.pos = self.pos.saturating_add(consumed);
        self.line = self.line.saturating_add(1);
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }

    /// The next whitespace-delimited token, or `None` at the end of the input.
    fn token(&mut self) -> Option<&'a [u8]> {
        while let Some(&b) = self.bytes.get(self.pos) {
            if !b.is_ascii_whitespace() {
                break;
            }
            if b == b'\n' {
                self.line = self.line.saturating_add(1);
            }
            self.pos = self.pos.saturating_add(1);
        }
        self.mark();
        let start = self.pos;
        while let Some(&b) = self.bytes.get(self.pos) {
            if b.is_ascii_whitespace() {
                break;
            }
            self.pos = self.pos.saturating_add(1);
        }
        self.bytes.get(start..self.pos).filter(|t| !t.is_empty())
    }

    fn expect_token(&mut self, what: &str) -> Result<&'a [u8]> {
        self.token()
            .ok_or_else(|| self.err(format!("unexpected end of file: expected {what}")))
    }

    /// The next value of an ASCII data block.
    fn data_token(&mut self, what: &str) -> Result<&'a [u8]> {
        self.token()
            .ok_or_else(|| self.err(format!("unexpected end of file in the {what} data")))
    }

    fn count(&mut self, what: &str) -> Result<usize> {
        let t = self.expect_token(what)?;
        std::str::from_utf8(t)
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            .ok_or_else(|| {
                self.err(format!(
                    "{what}: expected a non-negative integer, found `{}`",
                    quote(t)
                ))
            })
    }

    fn scalar(&mut self, what: &str) -> Result<Scalar> {
        let t = self.expect_token(what)?;
        Scalar::parse(t).ok_or_else(|| {
            self.err(format!(
                "{what}: unsupported data type `{}` (expected float, double or an integer type)",
                quote(t)
            ))
        })
    }

    /// In binary files, finish the header line so that the data starts right after its `\n`.
    fn end_header(&mut self, what: &str) -> Result<()> {
        if !self.binary {
            return Ok(());
        }
        while let Some(&b) = self.bytes.get(self.pos) {
            match b {
                b' ' | b'\t' | b'\r' => self.pos = self.pos.saturating_add(1),
                b'\n' => {
                    self.pos = self.pos.saturating_add(1);
                    self.line = self.line.saturating_add(1);
                    return Ok(());
                }
                _ => {
                    self.mark();
                    return Err(self.err(format!("unexpected data on the {what} line")));
                }
            }
        }
        Ok(())
    }

    /// Error unless `n` values of `scalar` can still be in the file (ASCII values take at
    /// least two bytes each, but the last), so that absurd counts allocate nothing.
    fn check_count(&self, n: usize, scalar: Scalar, what: &str) -> Result<()> {
        let fits = if self.binary {
            n.checked_mul(scalar.size())
                .is_some_and(|need| need <= self.remaining())
        } else {
            n.checked_mul(2)
                .is_some_and(|need| need <= self.remaining().saturating_add(1))
        };
        if fits {
            Ok(())
        } else {
            Err(self.err(format!(
                "{what}: the file declares {n} values, more than its remaining {} bytes can hold \
                 (truncated or corrupt file?)",
                self.remaining()
            )))
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        self.mark();
        let end = self.pos.checked_add(n);
        let Some(chunk) = end.and_then(|end| self.bytes.get(self.pos..end)) else {
            return Err(self.err(format!("unexpected end of file in {what}")));
        };
        self.pos = self.pos.saturating_add(n);
        Ok(chunk)
    }

    /// Step over `n` values of `scalar` (binary bytes or ASCII tokens).
    fn skip_values(&mut self, n: usize, scalar: Scalar, what: &str) -> Result<()> {
        self.check_count(n, scalar, what)?;
        if self.binary {
            self.take(n.saturating_mul(scalar.size()), what)?;
        } else {
            for _ in 0..n {
                self.data_token(what)?;
            }
        }
        Ok(())
    }

    fn values_f64(&mut self, n: usize, scalar: Scalar, what: &str) -> Result<Vec<f64>> {
        self.check_count(n, scalar, what)?;
        let mut out = Vec::with_capacity(n);
        if self.binary {
            let data = self.take(n.saturating_mul(scalar.size()), what)?;
            out.extend(
                data.chunks_exact(scalar.size())
                    .map(|b| scalar.decode_f64(b)),
            );
        } else {
            for _ in 0..n {
                let t = self.data_token(what)?;
                let v = std::str::from_utf8(t)
                    .ok()
                    .and_then(|s| s.parse::<f64>().ok());
                let v = v.ok_or_else(|| {
                    self.err(format!("{what}: expected a number, found `{}`", quote(t)))
                })?;
                out.push(v);
            }
        }
        Ok(out)
    }

    fn values_i64(&mut self, n: usize, scalar: Scalar, what: &str) -> Result<Vec<i64>> {
        if !scalar.is_integer() {
            return Err(self.err(format!("{what} must have an integer data type")));
        }
        self.check_count(n, scalar, what)?;
        let mut out = Vec::with_capacity(n);
        if self.binary {
            let data = self.take(n.saturating_mul(scalar.size()), what)?;
            for (i, b) in data.chunks_exact(scalar.size()).enumerate() {
                let v = scalar.decode_i64(b).ok_or_else(|| {
                    self.err(format!(
                        "{what}: value {i} does not fit in a 64-bit integer"
                    ))
                })?;
                out.push(v);
            }
        } else {
            for _ in 0..n {
                let t = self.data_token(what)?;
                let v = std::str::from_utf8(t)
                    .ok()
                    .and_then(|s| s.parse::<i64>().ok());
                let v = v.ok_or_else(|| {
                    self.err(format!("{what}: expected an integer, found `{}`", quote(t)))
                })?;
                out.push(v);
            }
        }
        Ok(out)
    }

    /// The three header lines: version, title (any bytes), `ASCII` or `BINARY`. Returns the
    /// major version.
    fn header(&mut self) -> Result<u32> {
        let first = self.raw_line().unwrap_or_default();
        let words: Vec<&str> = std::str::from_utf8(first)
            .unwrap_or_default()
            .split_ascii_whitespace()
            .collect();
        let (version, major) = match words.as_slice() {
            ["#", vtk, datafile, version_word, v]
                if is(vtk.as_bytes(), "vtk")
                    && is(datafile.as_bytes(), "DataFile")
                    && is(version_word.as_bytes(), "Version") =>
            {
                (*v, v.split('.').next().and_then(|m| m.parse::<u32>().ok()))
            }
            _ => {
                return Err(self.err(
                    "not a legacy VTK file: the first line must be `# vtk DataFile Version x.x`",
                ));
            }
        };
        if !matches!(major, Some(2..=5)) || version.parse::<f64>().is_err() {
            return Err(self.err(format!(
                "unsupported legacy VTK version `{}`: supported are 2.0, 3.0, 4.x and 5.1",
                quote(version.as_bytes())
            )));
        }
        if self.raw_line().is_none() {
            return Err(self.err("unexpected end of file: expected the title line"));
        }
        let format = self.raw_line().unwrap_or_default().trim_ascii();
        if is(format, "BINARY") {
            self.binary = true;
        } else if !is(format, "ASCII") {
            return Err(self.err(format!(
                "the third line must be ASCII or BINARY, found `{}`",
                quote(format)
            )));
        }
        Ok(major.unwrap_or_default())
    }

    /// `DATASET UNSTRUCTURED_GRID`.
    fn dataset(&mut self) -> Result<()> {
        let keyword = self.expect_token("DATASET")?;
        if !is(keyword, "DATASET") {
            return Err(self.err(format!("expected DATASET, found `{}`", quote(keyword))));
        }
        let kind = self.expect_token("the dataset type")?;
        if !is(kind, "UNSTRUCTURED_GRID") {
            return Err(self.err(format!(
                "unsupported dataset type `{}`: only UNSTRUCTURED_GRID (a volume mesh) can be read",
                quote(kind)
            )));
        }
        Ok(())
    }

    /// `POINTS n type` and its data.
    fn points(&mut self) -> Result<Vec<[f64; 3]>> {
        let at = self.here();
        let n = self.count("number of points")?;
        let scalar = self.scalar("POINTS")?;
        self.end_header("POINTS")?;
        let n3 = n
            .checked_mul(3)
            .ok_or_else(|| self.err(format!("number of points {n} is too large")))?;
        let values = self.values_f64(n3, scalar, "POINTS")?;
        let mut points = Vec::with_capacity(n);
        for (i, p) in values.chunks_exact(3).enumerate() {
            if let [x, y, z] = *p {
                if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                    return Err(self.err_at(
                        at,
                        format!("point {i} (0-based) of POINTS has a non-finite coordinate"),
                    ));
                }
                points.push([x, y, z]);
            }
        }
        Ok(points)
    }

    /// Classic `CELLS n size`: for each cell its point count, then the point ids.
    fn cells_classic(&mut self) -> Result<Cells> {
        let at = self.here();
        let n = self.count("number of cells")?;
        let size = self.count("CELLS size")?;
        self.end_header("CELLS")?;
        if n > size {
            return Err(self.err_at(
                at,
                format!("CELLS declares {n} cells in only {size} values"),
            ));
        }
        let data = self.values_i64(size, Scalar::I32, "CELLS")?;
        let mut offsets = Vec::with_capacity(n.saturating_add(1));
        offsets.push(0);
        let mut conn = Vec::with_capacity(size.saturating_sub(n));
        let mut p: usize = 0;
        for i in 0..n {
            let k = data
                .get(p)
                .copied()
                .ok_or_else(|| self.err_at(at, format!("CELLS data ends in cell {i} of {n}")))?;
            let ids = usize::try_from(k).ok().and_then(|k| {
                let start = p.checked_add(1)?;
                let end = start.checked_add(k)?;
                Some((data.get(start..end)?, end))
            });
            let (ids, end) = ids.ok_or_else(|| {
                self.err_at(
                    at,
                    format!("cell {i} claims {k} points, which the CELLS data does not hold"),
                )
            })?;
            conn.extend_from_slice(ids);
            offsets.push(conn.len());
            p = end;
        }
        if p != size {
            return Err(self.err_at(
                at,
                format!("CELLS declares {size} values but its {n} cells use {p}"),
            ));
        }
        Ok(Cells { offsets, conn, at })
    }

    /// Version 5.x `CELLS n_offsets n_connectivity` with `OFFSETS` and `CONNECTIVITY` arrays.
    fn cells_offsets(&mut self) -> Result<Cells> {
        let at = self.here();
        let n_offsets = self.count("number of offsets")?;
        let n_conn = self.count("connectivity size")?;
        self.end_header("CELLS")?;
        let mut arrays = [Vec::new(), Vec::new()];
        for (array, (name, n)) in arrays
            .iter_mut()
            .zip([("OFFSETS", n_offsets), ("CONNECTIVITY", n_conn)])
        {
            let keyword = self.expect_token(name)?;
            if !is(keyword, name) {
                return Err(self.err(format!("expected {name}, found `{}`", quote(keyword))));
            }
            let scalar = self.scalar(name)?;
            self.end_header(name)?;
            *array = self.values_i64(n, scalar, name)?;
        }
        let [raw_offsets, conn] = arrays;
        let mut offsets = Vec::with_capacity(raw_offsets.len().max(1));
        if raw_offsets.is_empty() {
            offsets.push(0);
        }
        for (i, &o) in raw_offsets.iter().enumerate() {
            let previous = offsets.last().copied();
            let o = usize::try_from(o)
                .ok()
                .filter(|&o| previous.is_none_or(|prev| o >= prev) && o <= conn.len())
                .filter(|&o| i > 0 || o == 0);
            let o = o.ok_or_else(|| {
                self.err_at(
                    at,
                    format!(
                        "OFFSETS value {i} is invalid: offsets must start at 0, never decrease \
                         and not exceed the connectivity size {}",
                        conn.len()
                    ),
                )
            })?;
            offsets.push(o);
        }
        if offsets.last() != Some(&conn.len()) {
            return Err(self.err_at(
                at,
                format!(
                    "the last offset must equal the connectivity size {}",
                    conn.len()
                ),
            ));
        }
        Ok(Cells { offsets, conn, at })
    }

    /// `CELL_TYPES n` and its data.
    fn cell_types(&mut self) -> Result<Vec<i64>> {
        let n = self.count("number of cell types")?;
        self.end_header("CELL_TYPES")?;
        self.values_i64(n, Scalar::I32, "CELL_TYPES")
    }

    /// `FIELD name n_arrays`, then per array `name components tuples type` and its data.
    fn skip_field(&mut self) -> Result<()> {
        self.expect_token("the FIELD name")?;
        let n_arrays = self.count("number of FIELD arrays")?;
        self.end_header("FIELD")?;
        let mut done = 0;
        while done < n_arrays {
            let name = self.expect_token("a FIELD array")?;
            if is(name, "METADATA") {
                self.skip_metadata()?;
                continue;
            }
            done += 1;
            if is(name, "NULL_ARRAY") {
                continue;
            }
            let components = self.count("number of components")?;
            let tuples = self.count("number of tuples")?;
            let scalar = self.scalar("FIELD array")?;
            self.end_header("FIELD array")?;
            let n = components
                .checked_mul(tuples)
                .ok_or_else(|| self.err("FIELD array size overflows"))?;
            self.skip_values(n, scalar, "a FIELD array")?;
        }
        Ok(())
    }

    /// `METADATA` (text even in binary files): lines up to the next blank one.
    fn skip_metadata(&mut self) -> Result<()> {
        let at = self.here();
        self.raw_line(); // the rest of the METADATA line
        loop {
            match self.raw_line() {
                Some(line) if line.trim_ascii().is_empty() => return Ok(()),
                Some(_) => {}
                None => {
                    return Err(self.err_at(at, "METADATA block is not ended by a blank line"));
                }
            }
        }
    }

    /// Keep the `VTK_TETRA` and `VTK_QUADRATIC_TETRA` cells, checking their point ids and that
    /// they are not mixed.
    fn assemble(&self, nodes: Vec<[f64; 3]>, cells: Cells, types: Vec<i64>) -> Result<RawMesh> {
        let n_cells = cells.offsets.len().saturating_sub(1);
        let at = cells.at;
        if types.len() != n_cells {
            return Err(self.err_at(
                at,
                format!(
                    "CELL_TYPES lists {} cells but CELLS holds {n_cells}",
                    types.len()
                ),
            ));
        }
        let n_points = nodes.len();
        let mut mesh = RawMesh {
            nodes,
            ..RawMesh::default()
        };
        // (tetrahedron index, cell id) of the linear and of the quadratic tetrahedra.
        let (mut linear, mut quadratic) = (Vec::new(), Vec::new());
        for (i, (&cell_type, span)) in types.iter().zip(cells.offsets.windows(2)).enumerate() {
            let (n, name) = match cell_type {
                VTK_TETRA => (4, "VTK_TETRA"),
                VTK_QUADRATIC_TETRA => (10, "VTK_QUADRATIC_TETRA"),
                _ => {
                    mesh.skipped_cells = mesh.skipped_cells.saturating_add(1);
                    continue;
                }
            };
            let ids = match *span {
                [a, b] => cells.conn.get(a..b).unwrap_or_default(),
                _ => &[],
            };
            if ids.len() != n {
                return Err(self.err_at(
                    at,
                    format!(
                        "cell {i} is a {name} (type {cell_type}) but has {} points, not {n}",
                        ids.len()
                    ),
                ));
            }
            let mut nodes = [0; 10];
            for (slot, &id) in nodes.iter_mut().zip(ids) {
                *slot = usize::try_from(id)
                    .ok()
                    .filter(|&k| k < n_points)
                    .ok_or_else(|| {
                        self.err_at(
                            at,
                            format!(
                                "cell {i} ({name}) references point {id}, but the file has \
                                 {n_points} points"
                            ),
                        )
                    })?;
            }
            let e = mesh.tets.len();
            mesh.tets.push([nodes[0], nodes[1], nodes[2], nodes[3]]);
            if n == 10 {
                mesh.edge_nodes
                    .push([nodes[4], nodes[5], nodes[6], nodes[7], nodes[8], nodes[9]]);
                quadratic.push((e, i));
            } else {
                linear.push((e, i));
            }
        }
        if !linear.is_empty() && !quadratic.is_empty() {
            let (few, few_name, many_name) = if linear.len() <= quadratic.len() {
                (
                    &linear,
                    "VTK_TETRA (type 10)",
                    "VTK_QUADRATIC_TETRA (type 24)",
                )
            } else {
                (
                    &quadratic,
                    "VTK_QUADRATIC_TETRA (type 24)",
                    "VTK_TETRA (type 10)",
                )
            };
            let cell_ids: Vec<String> = few.iter().take(10).map(|(_, c)| c.to_string()).collect();
            let more = if few.len() > 10 { ", ..." } else { "" };
            return Err(Error::mesh(
                self.file.map(Path::to_path_buf),
                format!(
                    "the file mixes {} linear and {} quadratic tetrahedra; a mesh must be all \
                     one order: the {few_name} cells (cell ids {}{more}) sit among {many_name} \
                     ones. Export the whole mesh at one order",
                    linear.len(),
                    quadratic.len(),
                    cell_ids.join(", ")
                ),
                few.iter().map(|&(e, _)| e).collect(),
            ));
        }
        Ok(mesh)
    }
}

/// Case-insensitive keyword comparison (the VTK reader lower-cases keywords too).
fn is(token: &[u8], keyword: &str) -> bool {
    token.eq_ignore_ascii_case(keyword.as_bytes())
}

/// At most 40 bytes of `t` as text, for quoting file content in messages.
fn quote(t: &[u8]) -> String {
    let s = String::from_utf8_lossy(t.get(..40).unwrap_or(t));
    if t.len() > 40 {
        format!("{s}...")
    } else {
        s.into_owned()
    }
}

/// The first bytes of `b` as an array (zero-padded if short; callers pass exact lengths).
fn array<const N: usize>(b: &[u8]) -> [u8; N] {
    let mut a = [0; N];
    for (d, s) in a.iter_mut().zip(b) {
        *d = *s;
    }
    a
}

#[cfg(test)]
mod tests;
