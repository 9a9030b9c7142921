//! Reader for Gmsh `.msh` meshes: MSH 4.1 (ASCII or binary, either endianness) and MSH 2.2
//! (ASCII).
//!
//! Tetrahedra are the mesh: 4-node (Gmsh element type 4) or 10-node (type 11, second order,
//! its mid-edge nodes translated to [`super::EDGES`] order). A file must hold tetrahedra of one
//! order only. Every other element is counted in [`RawMesh::skipped_cells`]; of those, the
//! triangles (3-node type 2, 6-node type 9) that belong to a physical group are kept in
//! [`PhysicalGroups::triangles`], beside the tetrahedra's physical groups and the
//! `$PhysicalNames` ([`read_msh_with_groups`]; a cavity wall or a material region names
//! them). Gmsh node tags may be sparse: they become 0-based indices in the order the nodes
//! appear.
//!
//! Physical groups: in MSH 2.2 an element's first tag is its physical group (0 or no tag:
//! none), and Gmsh writes an element once per physical group it belongs to, so repeated
//! elements (the same nodes in the same order) are kept once with all their groups. In MSH 4.1
//! an element has the physical groups of its entity, from `$Entities`. A negative physical tag
//! counts as its absolute value.
//!
//! Sections other than `$MeshFormat`, `$PhysicalNames`, `$Entities`, `$Nodes` and `$Elements`
//! are skipped. The input is untrusted: every count is checked against the bytes that remain
//! before anything is allocated from it, and every failure is an [`Error::MeshParse`] with the
//! line (ASCII) or the byte offset (binary) where it happened.

use super::groups::{GroupTriangle, PhysicalGroups, PhysicalName, TagSets};
use super::{EDGES, RawMesh};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::path::Path;

/// Gmsh element type of the 4-node tetrahedron.
const TET4: u64 = 4;
/// Gmsh element type of the 10-node (second-order) tetrahedron.
const TET10: u64 = 11;
/// Gmsh element type of the 3-node triangle.
const TRI3: u64 = 2;
/// Gmsh element type of the 6-node (second-order) triangle.
const TRI6: u64 = 9;

/// Gmsh's edges of the tetrahedron, in the order of its nodes 4..9 (`MTetrahedron::edges_tetra`
/// and the `MTetrahedron10` sketch in Gmsh's source: node 8 is on edge (3,2), node 9 on (3,1)).
const GMSH_EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [2, 0], [3, 0], [3, 2], [3, 1]];

/// For each of our mid-edge slots (in [`EDGES`] order), the Gmsh node (0..9) on that edge.
const FROM_GMSH: [usize; 6] = gmsh_slots();

const fn gmsh_slots() -> [usize; 6] {
    let mut out = [0; 6];
    let mut k = 0;
    while k < 6 {
        let [i, j] = EDGES[k];
        let mut g = 0;
        while g < 6 {
            let [a, b] = GMSH_EDGES[g];
            if (a == i && b == j) || (a == j && b == i) {
                out[k] = 4 + g;
            }
            g += 1;
        }
        k += 1;
    }
    out
}

/// Where an element's physical groups come from: its own tags (MSH 2.2) or its entity's
/// (MSH 4.1, resolved once `$Entities` is known).
#[derive(Debug, Clone, Copy)]
enum Groups {
    /// An index into the reader's [`TagSets`].
    Set(u32),
    /// The 4.1 entity (its dimension and tag) the element sits on.
    Entity(u8, i32),
}

/// Tetrahedra and triangles as read, before the orders are checked: corners, mid-edge nodes of
/// the quadratic ones, the Gmsh tags of each kind for the mixed-order error, and each
/// element's physical groups.
#[derive(Default)]
struct Tets {
    tets: Vec<[usize; 4]>,
    edge_nodes: Vec<[usize; 6]>,
    /// (read index, Gmsh tag) of the linear and of the quadratic tetrahedra.
    linear: Vec<(usize, u64)>,
    quadratic: Vec<(usize, u64)>,
    /// Per tetrahedron: its physical groups.
    groups: Vec<Groups>,
    /// Triangles (Gmsh tag, node indices in Gmsh order, groups).
    triangles: Vec<(u64, Vec<usize>, Groups)>,
    /// The distinct sets of physical tags.
    sets: TagSets,
    /// MSH 2.2: the element of each node list read so far (tetrahedra and triangles), so that
    /// an element repeated for another physical group is merged into the first.
    seen: HashMap<Vec<usize>, Seen>,
}

/// A node list met before: a tetrahedron or a triangle, by index.
#[derive(Debug, Clone, Copy)]
enum Seen {
    Tet(usize),
    Triangle(usize),
}

impl Tets {
    /// Add a tetrahedron from its node indices in Gmsh order (4 or 10 of them).
    fn push(&mut self, tag: u64, nodes: &[usize], groups: Groups) {
        if self.merge_repeat(nodes, groups).is_some() {
            return;
        }
        let e = self.tets.len();
        let corners = [nodes[0], nodes[1], nodes[2], nodes[3]];
        self.tets.push(corners);
        self.groups.push(groups);
        if nodes.len() == 10 {
            self.edge_nodes.push(FROM_GMSH.map(|g| nodes[g]));
            self.quadratic.push((e, tag));
        } else {
            self.linear.push((e, tag));
        }
        if matches!(groups, Groups::Set(_)) {
            self.seen.insert(nodes.to_vec(), Seen::Tet(e));
        }
    }

    /// Add a triangle from its node indices in Gmsh order (3 or 6 of them).
    fn push_triangle(&mut self, tag: u64, nodes: &[usize], groups: Groups) {
        if self.merge_repeat(nodes, groups).is_some() {
            return;
        }
        if matches!(groups, Groups::Set(_)) {
            self.seen
                .insert(nodes.to_vec(), Seen::Triangle(self.triangles.len()));
        }
        self.triangles.push((tag, nodes.to_vec(), groups));
    }

    /// MSH 2.2: when `nodes` repeats an element read before (Gmsh writes an element once per
    /// physical group), add `groups` to that element's and return it.
    fn merge_repeat(&mut self, nodes: &[usize], groups: Groups) -> Option<Seen> {
        let Groups::Set(new) = groups else {
            return None;
        };
        let seen = *self.seen.get(nodes)?;
        let slot = match seen {
            Seen::Tet(e) => &mut self.groups[e],
            Seen::Triangle(t) => &mut self.triangles[t].2,
        };
        if let Groups::Set(old) = *slot {
            *slot = Groups::Set(self.sets.union(old, new));
        }
        Some(seen)
    }

    /// Into `mesh` and the physical groups, or the error for a file mixing linear and quadratic
    /// tetrahedra (naming the elements of the less common order). `entities` maps a 4.1
    /// entity (dimension, tag) to its physical tags.
    fn finish(
        mut self,
        mesh: &mut RawMesh,
        names: Vec<PhysicalName>,
        entities: &HashMap<(u8, i32), Vec<i32>>,
        file: Option<&Path>,
    ) -> Result<PhysicalGroups> {
        if !self.linear.is_empty() && !self.quadratic.is_empty() {
            let (few, few_name, many_name) = if self.linear.len() <= self.quadratic.len() {
                (&self.linear, "4-node (type 4)", "10-node (type 11)")
            } else {
                (&self.quadratic, "10-node (type 11)", "4-node (type 4)")
            };
            let tags: Vec<String> = few.iter().take(10).map(|(_, t)| t.to_string()).collect();
            let more = if few.len() > 10 { ", ..." } else { "" };
            return Err(Error::mesh(
                file.map(Path::to_path_buf),
                format!(
                    "the file mixes {} linear and {} quadratic tetrahedra; a mesh must be all \
                     one order: the {few_name} tetrahedra (Gmsh tags {}{more}) sit among \
                     {many_name} ones. Re-export the whole mesh at one order (e.g. \
                     `gmsh -3 -order 2`)",
                    self.linear.len(),
                    self.quadratic.len(),
                    tags.join(", ")
                ),
                few.iter().map(|&(e, _)| e).collect(),
            ));
        }
        let mut resolve = |g: Groups| match g {
            Groups::Set(k) => k,
            Groups::Entity(dim, t) => entities
                .get(&(dim, t))
                .map_or(0, |tags| self.sets.intern(tags.clone())),
        };
        let tet_tags: Vec<u32> = self.groups.iter().map(|&g| resolve(g)).collect();
        let raw_triangles = std::mem::take(&mut self.triangles);
        let sets: Vec<u32> = raw_triangles.iter().map(|t| resolve(t.2)).collect();
        let triangles = raw_triangles
            .into_iter()
            .zip(sets)
            .filter(|&(_, k)| k != 0)
            .map(|((element, nodes, _), k)| GroupTriangle {
                element,
                nodes,
                tags: self.sets.get(k).to_vec(),
            })
            .collect();
        mesh.tets = self.tets;
        mesh.edge_nodes = self.edge_nodes;
        Ok(PhysicalGroups {
            names,
            tag_sets: self.sets.into_sets(),
            tet_tags,
            triangles,
        })
    }
}

/// Nodes of a Gmsh tetrahedron type, or `None` for other types.
fn tet_nodes(element_type: u64) -> Option<usize> {
    match element_type {
        TET4 => Some(4),
        TET10 => Some(10),
        _ => None,
    }
}

/// Nodes of a Gmsh triangle type, or `None` for other types.
fn triangle_nodes(element_type: u64) -> Option<usize> {
    match element_type {
        TRI3 => Some(3),
        TRI6 => Some(6),
        _ => None,
    }
}

const SUPPORTED: &str = "supported are MSH 2.2 (ASCII) and MSH 4.1 (ASCII or binary); \
                         re-export the mesh with `gmsh -format msh41` (or `-format msh22`)";

/// Parse a Gmsh `.msh` file held in `bytes`; `file` is only used in error messages. The
/// tetrahedra only: [`read_msh_with_groups`] keeps the physical groups too.
///
/// Formats: 4.1 ASCII and binary (the endianness is detected from the int `1` Gmsh writes after
/// the format line; `size_t` may be 4 or 8 bytes as declared), and 2.2 ASCII. `$Nodes` must come
/// before `$Elements`, as Gmsh writes them.
///
/// Errors: anything that is not such a file, an unsupported version, truncation, counts that do
/// not match the data, duplicate node tags, non-finite coordinates, a tetrahedron or triangle
/// with other than its type's number of nodes or referencing a node tag that `$Nodes` does not
/// define (the error names the element tag), in binary files element types whose node count is
/// unknown, a malformed `$PhysicalNames` or `$Entities`, and ([`Error::Mesh`]) a file holding
/// both 4-node and 10-node tetrahedra.
pub fn read_msh(bytes: &[u8], file: Option<&Path>) -> Result<RawMesh> {
    read_msh_with_groups(bytes, file).map(|(mesh, _)| mesh)
}

/// As [`read_msh`], with the file's physical groups: the names, each tetrahedron's groups (in
/// the order of [`RawMesh::tets`]) and the triangles that belong to a group (see the
/// [module documentation](self)).
pub fn read_msh_with_groups(
    bytes: &[u8],
    file: Option<&Path>,
) -> Result<(RawMesh, PhysicalGroups)> {
    let mut r = Reader::new(bytes, file);
    let version = r.mesh_format()?;
    let mut nodes = NodeTable::default();
    let mut mesh = RawMesh::default();
    let mut tets = Tets::default();
    let mut names = Vec::new();
    let mut entities = HashMap::new();
    let (mut seen_nodes, mut seen_elements) = (false, false);
    let (mut seen_names, mut seen_entities) = (false, false);
    while let Some(header) = r.section_header()? {
        match header {
            "$PhysicalNames" => {
                if seen_names {
                    return Err(r.err("a second $PhysicalNames section (only one is supported)"));
                }
                seen_names = true;
                names = r.physical_names()?;
                r.expect_line("$EndPhysicalNames")?;
            }
            "$Entities" if version == Version::V4 => {
                if seen_entities {
                    return Err(r.err("a second $Entities section (only one is supported)"));
                }
                seen_entities = true;
                entities = if r.binary.is_some() {
                    r.entities_v4_binary()?
                } else {
                    r.entities_v4_ascii()?
                };
                r.expect_line("$EndEntities")?;
            }
            "$Nodes" => {
                if seen_nodes {
                    return Err(r.err("a second $Nodes section (only one is supported)"));
                }
                seen_nodes = true;
                match (version, r.binary.is_some()) {
                    (Version::V2, _) => r.nodes_v2(&mut nodes)?,
                    (Version::V4, false) => r.nodes_v4_ascii(&mut nodes)?,
                    (Version::V4, true) => r.nodes_v4_binary(&mut nodes)?,
                }
                r.expect_line("$EndNodes")?;
            }
            "$Elements" => {
                if !seen_nodes {
                    return Err(r.err("$Elements comes before $Nodes"));
                }
                if seen_elements {
                    return Err(r.err("a second $Elements section (only one is supported)"));
                }
                seen_elements = true;
                match (version, r.binary.is_some()) {
                    (Version::V2, _) => r.elements_v2(&nodes, &mut tets, &mut mesh)?,
                    (Version::V4, false) => r.elements_v4_ascii(&nodes, &mut tets, &mut mesh)?,
                    (Version::V4, true) => r.elements_v4_binary(&nodes, &mut tets, &mut mesh)?,
                }
                r.expect_line("$EndElements")?;
            }
            other => r.skip_section(other)?,
        }
    }
    if !seen_elements {
        return Err(r.err("the file has no $Elements section"));
    }
    let groups = tets.finish(&mut mesh, names, &entities, file)?;
    mesh.nodes = nodes.coords;
    log::debug!(
        "read msh: {} nodes, {} tetrahedra ({}), {} other elements skipped ({} triangles in \
         physical groups kept)",
        mesh.nodes.len(),
        mesh.tets.len(),
        if mesh.edge_nodes.is_empty() {
            "linear"
        } else {
            "quadratic"
        },
        mesh.skipped_cells,
        groups.triangles.len()
    );
    Ok((mesh, groups))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Version {
    V2,
    V4,
}

/// Layout of binary data, from the `$MeshFormat` section.
#[derive(Debug, Clone, Copy)]
struct Binary {
    little_endian: bool,
    /// Width of Gmsh's `size_t` (4 or 8 bytes).
    size_t: usize,
}

/// Node coordinates in order of appearance and the map from Gmsh tag to index.
#[derive(Default)]
struct NodeTable {
    coords: Vec<[f64; 3]>,
    index: HashMap<u64, usize>,
}

/// Nodes per element for the Gmsh element types whose size is fixed (from `GmshDefines.h`: the
/// number in each type's name). Needed to step over elements in binary files.
fn nodes_per_element(element_type: u64) -> Option<usize> {
    const UP_TO_33: [usize; 33] = [
        2, 3, 4, 4, 8, 6, 5, 3, 6, 9, 10, 27, 18, 14, 1, 8, 20, 15, 13, 9, 10, 12, 15, 15, 21, 4,
        5, 6, 20, 35, 56, 22, 28,
    ];
    const FROM_36_TO_66: [usize; 31] = [
        16, 25, 36, 12, 16, 20, 28, 36, 45, 55, 66, 49, 64, 81, 100, 121, 18, 21, 24, 27, 30, 24,
        28, 32, 36, 40, 7, 8, 9, 10, 11,
    ];
    let i = usize::try_from(element_type).ok()?;
    match i {
        1..=33 => UP_TO_33.get(i - 1).copied(),
        36..=66 => FROM_36_TO_66.get(i - 36).copied(),
        71..=75 => [84, 120, 165, 220, 286].get(i - 71).copied(),
        79..=83 => [74, 100, 130, 164, 202].get(i - 79).copied(),
        90 => Some(40),
        91 => Some(75),
        92..=98 => [64, 125, 216, 343, 512, 729, 1000].get(i - 92).copied(),
        _ => None,
    }
}

/// A cursor over the file with the position of the last thing read, for error messages.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// 1-based number of the line starting at `pos` (meaningful in ASCII files).
    next_line: usize,
    /// Line and byte offset of the last line or value read.
    line: usize,
    offset: usize,
    file: Option<&'a Path>,
    binary: Option<Binary>,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8], file: Option<&'a Path>) -> Self {
        Reader {
            bytes,
            pos: 0,
            next_line: 1,
            line: 1,
            offset: 0,
            file,
            binary: None,
        }
    }

    /// A parse error at the last position read: the line in ASCII files, the byte offset in
    /// binary ones (where line numbers mean nothing).
    fn err(&self, message: impl std::fmt::Display) -> Error {
        let file = self.file.map(Path::to_path_buf);
        if self.binary.is_some() {
            let message = format!("{message} (at byte offset {})", self.offset);
            Error::mesh_parse(file, None, message)
        } else {
            Error::mesh_parse(file, Some(self.line), message.to_string())
        }
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }

    /// The next line without its `\n` or `\r\n`, or `None` at the end of the input.
    fn raw_line(&mut self) -> Option<&'a [u8]> {
        self.offset = self.pos;
        self.line = self.next_line;
        let rest = self.bytes.get(self.pos..).filter(|r| !r.is_empty())?;
        let (line, consumed) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => (rest.get(..n).unwrap_or_default(), n.saturating_add(1)),
            None => (rest, rest.len()),
        };
        self.pos = self.pos.saturating_add(consumed);
        self.next_line = self.next_line.saturating_add(1);
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }

    /// The next non-blank line as trimmed text; `expected` describes it for error messages.
    fn line(&mut self, expected: &str) -> Result<&'a str> {
        loop {
            let Some(raw) = self.raw_line() else {
                return Err(self.err(format!("unexpected end of file: expected {expected}")));
            };
            let text = std::str::from_utf8(raw).map_err(|_| {
                self.err(format!(
                    "expected {expected}, found bytes that are not UTF-8 text"
                ))
            })?;
            let text = text.trim();
            if !text.is_empty() {
                return Ok(text);
            }
        }
    }

    fn fields(&mut self, expected: &str) -> Result<std::str::SplitAsciiWhitespace<'a>> {
        Ok(self.line(expected)?.split_ascii_whitespace())
    }

    fn expect_line(&mut self, want: &str) -> Result<()> {
        let found = self.line(want)?;
        if found == want {
            Ok(())
        } else {
            Err(self.err(format!("expected {want}, found `{}`", shorten(found))))
        }
    }

    /// Error if `fields` has anything left after `what`.
    fn no_more(&self, mut fields: std::str::SplitAsciiWhitespace<'_>, what: &str) -> Result<()> {
        match fields.next() {
            Some(extra) => Err(self.err(format!("unexpected `{}` after {what}", shorten(extra)))),
            None => Ok(()),
        }
    }

    fn uint(&self, token: Option<&str>, what: &str) -> Result<u64> {
        let token = token.ok_or_else(|| self.err(format!("missing {what}")))?;
        token.parse::<u64>().map_err(|_| {
            let hint = if token.starts_with('$') {
                " (the section holds fewer entries than its header declares?)"
            } else {
                ""
            };
            self.err(format!(
                "{what}: expected a non-negative integer, found `{}`{hint}",
                shorten(token)
            ))
        })
    }

    fn count(&self, token: Option<&str>, what: &str) -> Result<usize> {
        let n = self.uint(token, what)?;
        usize::try_from(n).map_err(|_| self.err(format!("{what} {n} is too large")))
    }

    fn int(&self, token: Option<&str>, what: &str) -> Result<i64> {
        let token = token.ok_or_else(|| self.err(format!("missing {what}")))?;
        token.parse::<i64>().map_err(|_| {
            self.err(format!(
                "{what}: expected an integer, found `{}`",
                shorten(token)
            ))
        })
    }

    fn real(&self, token: Option<&str>, what: &str) -> Result<f64> {
        let token = token.ok_or_else(|| self.err(format!("missing {what}")))?;
        match token.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(self.err(format!("{what} `{}` is not finite", shorten(token)))),
            Err(_) => Err(self.err(format!(
                "{what}: expected a number, found `{}`",
                shorten(token)
            ))),
        }
    }

    /// Error unless `count` records of at least `record_bytes` each fit in the rest of the file,
    /// so that nothing is allocated from an absurd count.
    fn check_count(&self, count: usize, record_bytes: usize, what: &str) -> Result<()> {
        match count.checked_mul(record_bytes) {
            Some(need) if need <= self.remaining() => Ok(()),
            _ => Err(self.err(format!(
                "the file declares {count} {what}, more than its remaining {} bytes can hold \
                 (truncated or corrupt file?)",
                self.remaining()
            ))),
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        self.offset = self.pos;
        let end = self.pos.checked_add(n);
        let Some(chunk) = end.and_then(|end| self.bytes.get(self.pos..end)) else {
            return Err(self.err(format!("unexpected end of file while reading {what}")));
        };
        self.pos = self.pos.saturating_add(n);
        Ok(chunk)
    }

    fn layout(&self) -> Binary {
        self.binary.unwrap_or(Binary {
            little_endian: true,
            size_t: 8,
        })
    }

    fn bin_i32(&mut self, what: &str) -> Result<i32> {
        let b: [u8; 4] = array(self.take(4, what)?);
        Ok(if self.layout().little_endian {
            i32::from_le_bytes(b)
        } else {
            i32::from_be_bytes(b)
        })
    }

    fn bin_size(&mut self, what: &str) -> Result<u64> {
        let Binary {
            little_endian,
            size_t,
        } = self.layout();
        let b = self.take(size_t, what)?;
        Ok(match (size_t, little_endian) {
            (4, true) => u64::from(u32::from_le_bytes(array(b))),
            (4, false) => u64::from(u32::from_be_bytes(array(b))),
            (_, true) => u64::from_le_bytes(array(b)),
            (_, false) => u64::from_be_bytes(array(b)),
        })
    }

    fn bin_count(&mut self, what: &str) -> Result<usize> {
        let n = self.bin_size(what)?;
        usize::try_from(n).map_err(|_| self.err(format!("{what} {n} is too large")))
    }

    fn bin_f64(&mut self, what: &str) -> Result<f64> {
        let b: [u8; 8] = array(self.take(8, what)?);
        Ok(if self.layout().little_endian {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }

    /// `$MeshFormat ... $EndMeshFormat`, which must open the file. Sets the binary layout.
    fn mesh_format(&mut self) -> Result<Version> {
        // Binary garbage fails here, as not text: say what the file should have been.
        let first = self.line("$MeshFormat").map_err(|e| match e {
            Error::MeshParse { message, .. } if message.contains("not UTF-8") => {
                self.err("not a Gmsh mesh: the file must start with $MeshFormat, not binary data")
            }
            other => other,
        })?;
        if first != "$MeshFormat" {
            return Err(self.err("not a Gmsh mesh: the file must start with $MeshFormat"));
        }
        let line = self.line("the format line `version file-type data-size`")?;
        let mut f = line.split_ascii_whitespace();
        let version_text = f.next().unwrap_or_default();
        let file_type = self.uint(f.next(), "file type")?;
        let data_size = self.count(f.next(), "data size")?;
        self.no_more(f, "the data size")?;
        let version = match version_text.parse::<f64>() {
            Ok(v) if (v - 2.2).abs() < 1e-9 => Version::V2,
            Ok(v) if (v - 4.1).abs() < 1e-9 => Version::V4,
            _ => {
                return Err(self.err(format!(
                    "unsupported MSH version `{}`: {SUPPORTED}",
                    shorten(version_text)
                )));
            }
        };
        match file_type {
            0 => {}
            1 if version == Version::V2 => {
                return Err(self.err(format!("binary MSH 2.2 is not supported: {SUPPORTED}")));
            }
            1 => {
                if data_size != 4 && data_size != 8 {
                    return Err(self.err(format!(
                        "data size (size of size_t) must be 4 or 8, found {data_size}"
                    )));
                }
                let marker_at = self.pos;
                let b: [u8; 4] = array(self.take(4, "the binary endianness marker")?);
                let little_endian = if i32::from_le_bytes(b) == 1 {
                    true
                } else if i32::from_be_bytes(b) == 1 {
                    false
                } else {
                    return Err(self.err(format!(
                        "the binary endianness marker after the format line should be the \
                         int 1, found bytes {b:02x?} at byte offset {marker_at}"
                    )));
                };
                self.binary = Some(Binary {
                    little_endian,
                    size_t: data_size,
                });
            }
            _ => {
                return Err(self.err(format!(
                    "file type must be 0 (ASCII) or 1 (binary), found {file_type}"
                )));
            }
        }
        self.expect_line("$EndMeshFormat")?;
        Ok(version)
    }

    /// The next `$Section` line, or `None` at the end of the file.
    fn section_header(&mut self) -> Result<Option<&'a str>> {
        loop {
            let Some(raw) = self.raw_line() else {
                return Ok(None);
            };
            let text = raw.trim_ascii();
            if text.is_empty() {
                continue;
            }
            return match std::str::from_utf8(text) {
                Ok(t) if t.starts_with('$') && !t.starts_with("$End") => Ok(Some(t)),
                Ok(t) => Err(self.err(format!(
                    "expected a section header such as $Nodes, found `{}`",
                    shorten(t)
                ))),
                Err(_) => Err(self.err(
                    "expected a section header such as $Nodes, found bytes that are not text",
                )),
            };
        }
    }

    /// Step over a section this reader does not use, up to its `$End...` line.
    fn skip_section(&mut self, header: &str) -> Result<()> {
        let name = header.get(1..).unwrap_or_default();
        let end = format!("$End{name}");
        log::debug!("skipping msh section {header}");
        let opened_at = self.line;
        if self.binary.is_some() {
            // Binary payloads may hold any byte, so look for the closing marker itself.
            let rest = self.bytes.get(self.pos..).unwrap_or_default();
            let found = rest.windows(end.len()).position(|w| w == end.as_bytes());
            let Some(i) = found else {
                return Err(self.err(format!("section {header} is not closed by {end}")));
            };
            self.pos = self.pos.saturating_add(i).saturating_add(end.len());
            self.raw_line();
            return Ok(());
        }
        while let Some(raw) = self.raw_line() {
            if raw.trim_ascii() == end.as_bytes() {
                return Ok(());
            }
        }
        Err(self.err(format!(
            "section {header} opened at line {opened_at} is not closed by {end}"
        )))
    }

    fn add_node(&self, table: &mut NodeTable, tag: u64, p: [f64; 3]) -> Result<()> {
        match table.index.entry(tag) {
            Entry::Occupied(_) => Err(self.err(format!("node tag {tag} is defined twice"))),
            Entry::Vacant(slot) => {
                slot.insert(table.coords.len());
                table.coords.push(p);
                Ok(())
            }
        }
    }

    /// Map the node tags of element `element` to indices (in place, Gmsh order kept).
    fn tet(&self, table: &NodeTable, element: u64, tags: &[u64], out: &mut [usize]) -> Result<()> {
        for (slot, &tag) in out.iter_mut().zip(tags) {
            *slot = *table.index.get(&tag).ok_or_else(|| {
                self.err(format!(
                    "element {element} references node {tag}, which $Nodes does not define"
                ))
            })?;
        }
        Ok(())
    }

    /// Read a tetrahedron's (`n` = 4 or 10) or a triangle's (`n` = 3 or 6, `triangle`) node
    /// tags from the rest of an ASCII element line and add it to `tets` with its physical
    /// `groups`.
    #[allow(clippy::too_many_arguments)]
    fn cell_ascii(
        &self,
        table: &NodeTable,
        element: u64,
        n: usize,
        triangle: bool,
        mut f: std::str::SplitAsciiWhitespace<'_>,
        tets: &mut Tets,
        groups: Groups,
    ) -> Result<()> {
        let mut tags = [0; 10];
        for tag in &mut tags[..n] {
            *tag = f
                .next()
                .and_then(|t| t.parse::<u64>().ok())
                .ok_or_else(|| self.arity_error(element, n, triangle))?;
        }
        if f.next().is_some() {
            return Err(self.arity_error(element, n, triangle));
        }
        let mut nodes = [0; 10];
        self.tet(table, element, &tags[..n], &mut nodes[..n])?;
        if triangle {
            tets.push_triangle(element, &nodes[..n], groups);
        } else {
            tets.push(element, &nodes[..n], groups);
        }
        Ok(())
    }

    fn arity_error(&self, element: u64, n: usize, triangle: bool) -> Error {
        let (kind, ty) = match (triangle, n) {
            (true, 6) => ("triangle", TRI6),
            (true, _) => ("triangle", TRI3),
            (false, 10) => ("tetrahedron", TET10),
            (false, _) => ("tetrahedron", TET4),
        };
        self.err(format!(
            "element {element} is a {n}-node {kind} (type {ty}) but does not list exactly \
             {n} integer node tags"
        ))
    }

    /// A physical tag as read (an int in Gmsh), by absolute value.
    fn physical_tag(&self, v: i64) -> Result<i32> {
        v.checked_abs()
            .and_then(|a| i32::try_from(a).ok())
            .ok_or_else(|| self.err(format!("physical tag {v} is out of range")))
    }

    /// `$PhysicalNames`: a count, then `dimension tag "name"` lines (ASCII in binary files too).
    fn physical_names(&mut self) -> Result<Vec<PhysicalName>> {
        let mut f = self.fields("the number of physical names")?;
        let n = self.count(f.next(), "number of physical names")?;
        self.no_more(f, "the number of physical names")?;
        self.check_count(n, 6, "physical names")?;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            let line = self.line("a physical name line `dimension tag \"name\"`")?;
            let mut f = line.splitn(3, |c: char| c.is_ascii_whitespace());
            let dim = self.uint(f.next(), "physical group dimension")?;
            if dim > 3 {
                return Err(self.err(format!(
                    "physical group dimension must be 0 to 3, found {dim}"
                )));
            }
            let tag = self.int(f.next(), "physical tag")?;
            let tag = self.physical_tag(tag)?;
            let rest = f.next().unwrap_or_default().trim();
            let name = rest
                .strip_prefix('"')
                .and_then(|r| r.strip_suffix('"'))
                .ok_or_else(|| {
                    self.err(format!(
                        "the physical name of group {tag} must be in double quotes, found `{}`",
                        shorten(rest)
                    ))
                })?;
            out.push(PhysicalName {
                dim: dim as u8,
                tag,
                name: name.to_string(),
            });
        }
        Ok(out)
    }

    /// MSH 4.1 ASCII `$Entities`: the physical tags of every surface and volume, by
    /// (dimension, entity tag). One entity per line: its tag, a point (points) or a bounding
    /// box (6 reals), its physical tags, and (curves, surfaces, volumes) its bounding entities.
    fn entities_v4_ascii(&mut self) -> Result<HashMap<(u8, i32), Vec<i32>>> {
        let names = [
            "number of points",
            "number of curves",
            "number of surfaces",
            "number of volumes",
        ];
        let counts = self.header4("the $Entities header", names)?;
        let mut out = HashMap::new();
        for (dim, &n) in counts.iter().enumerate() {
            let n = usize::try_from(n).map_err(|_| self.err("too many entities"))?;
            self.check_count(n, 2, "entities")?;
            for _ in 0..n {
                let mut f = self.fields("an entity line")?;
                let tag = self.int(f.next(), "entity tag")?;
                let tag = i32::try_from(tag)
                    .map_err(|_| self.err(format!("entity tag {tag} is out of range")))?;
                for _ in 0..if dim == 0 { 3 } else { 6 } {
                    self.real(f.next(), "entity coordinate")?;
                }
                let np = self.count(f.next(), "number of physical tags")?;
                let mut phys = Vec::with_capacity(np.min(64));
                for _ in 0..np {
                    let v = self.int(f.next(), "physical tag")?;
                    phys.push(self.physical_tag(v)?);
                }
                if dim > 0 {
                    let nb = self.count(f.next(), "number of bounding entities")?;
                    for _ in 0..nb {
                        self.int(f.next(), "bounding entity tag")?;
                    }
                }
                self.no_more(f, "the entity")?;
                if dim >= 2 && !phys.is_empty() {
                    out.insert((dim as u8, tag), phys);
                }
            }
        }
        Ok(out)
    }

    /// MSH 4.1 binary `$Entities`: as the ASCII layout, in binary ints, doubles and size_t's.
    fn entities_v4_binary(&mut self) -> Result<HashMap<(u8, i32), Vec<i32>>> {
        let size_t = self.layout().size_t;
        let mut counts = [0usize; 4];
        for c in &mut counts {
            *c = self.bin_count("the number of entities")?;
        }
        let mut out = HashMap::new();
        for (dim, &n) in counts.iter().enumerate() {
            let reals = if dim == 0 { 3 } else { 6 };
            let record = 4 + 8 * reals + size_t * if dim == 0 { 1 } else { 2 };
            self.check_count(n, record, "entities")?;
            for _ in 0..n {
                let tag = self.bin_i32("an entity tag")?;
                self.take(8 * reals, "an entity's coordinates")?;
                let np = self.bin_count("the number of physical tags")?;
                self.check_count(np, 4, "physical tags")?;
                let mut phys = Vec::with_capacity(np);
                for _ in 0..np {
                    let v = self.bin_i32("a physical tag")?;
                    phys.push(self.physical_tag(v.into())?);
                }
                if dim > 0 {
                    let nb = self.bin_count("the number of bounding entities")?;
                    self.check_count(nb, 4, "bounding entities")?;
                    self.take(4 * nb, "bounding entity tags")?;
                }
                if dim >= 2 && !phys.is_empty() {
                    out.insert((dim as u8, tag), phys);
                }
            }
        }
        Ok(out)
    }

    fn point_ascii(&self, f: &mut std::str::SplitAsciiWhitespace<'_>) -> Result<[f64; 3]> {
        Ok([
            self.real(f.next(), "x coordinate")?,
            self.real(f.next(), "y coordinate")?,
            self.real(f.next(), "z coordinate")?,
        ])
    }

    /// MSH 2.2 `$Nodes`: a count, then `tag x y z` lines.
    fn nodes_v2(&mut self, table: &mut NodeTable) -> Result<()> {
        let mut f = self.fields("the number of nodes")?;
        let n = self.count(f.next(), "number of nodes")?;
        self.no_more(f, "the number of nodes")?;
        self.check_count(n, 2, "nodes")?;
        table.index.reserve(n);
        for _ in 0..n {
            let mut f = self.fields("a node line `tag x y z`")?;
            let tag = self.uint(f.next(), "node tag")?;
            let p = self.point_ascii(&mut f)?;
            self.no_more(f, "the node coordinates")?;
            self.add_node(table, tag, p)?;
        }
        Ok(())
    }

    /// MSH 2.2 `$Elements`: a count, then `tag type ntags tags... nodes...` lines.
    fn elements_v2(
        &mut self,
        table: &NodeTable,
        tets: &mut Tets,
        mesh: &mut RawMesh,
    ) -> Result<()> {
        let mut f = self.fields("the number of elements")?;
        let n = self.count(f.next(), "number of elements")?;
        self.no_more(f, "the number of elements")?;
        self.check_count(n, 2, "elements")?;
        for _ in 0..n {
            let mut f = self.fields("an element line")?;
            let tag = self.uint(f.next(), "element tag")?;
            let element_type = self.uint(f.next(), "element type")?;
            let n_tags = self.uint(f.next(), "number of element tags")?;
            // The first tag is the physical group (0: none), the second the elementary entity.
            let mut physical = 0;
            for i in 0..n_tags {
                let v = self.int(f.next(), "element tag value")?;
                if i == 0 {
                    physical = v;
                }
            }
            let tri = triangle_nodes(element_type);
            if let Some(nn) = tet_nodes(element_type).or(tri) {
                let g = Groups::Set(match self.physical_tag(physical)? {
                    0 => 0,
                    p => tets.sets.intern(vec![p]),
                });
                self.cell_ascii(table, tag, nn, tri.is_some(), f, tets, g)?;
            }
            if tet_nodes(element_type).is_none() {
                mesh.skipped_cells = mesh.skipped_cells.saturating_add(1);
            }
        }
        Ok(())
    }

    /// Four integers of a 4.1 block or section header.
    fn header4(&mut self, expected: &str, names: [&str; 4]) -> Result<[u64; 4]> {
        let mut f = self.fields(expected)?;
        let mut out = [0; 4];
        for (v, name) in out.iter_mut().zip(names) {
            *v = self.uint(f.next(), name)?;
        }
        self.no_more(f, expected)?;
        Ok(out)
    }

    /// Validated entity dimension and parametric flag of a node block: the number of
    /// parametric coordinates per node.
    fn parametric_count(&self, dim: i64, parametric: i64) -> Result<usize> {
        let dim = usize::try_from(dim)
            .ok()
            .filter(|&d| d <= 3)
            .ok_or_else(|| self.err(format!("entity dimension must be 0 to 3, found {dim}")))?;
        match parametric {
            0 => Ok(0),
            1 => Ok(dim),
            _ => Err(self.err(format!(
                "parametric flag must be 0 or 1, found {parametric}"
            ))),
        }
    }

    /// MSH 4.1 ASCII `$Nodes`: blocks of tags, then the blocks' coordinates.
    fn nodes_v4_ascii(&mut self, table: &mut NodeTable) -> Result<()> {
        let names = [
            "number of entity blocks",
            "number of nodes",
            "min tag",
            "max tag",
        ];
        let [blocks, total, _, _] = self.header4("the $Nodes header", names)?;
        let start = table.coords.len();
        for _ in 0..blocks {
            let mut f = self.fields("a node block header")?;
            let dim = self.int(f.next(), "entity dimension")?;
            self.int(f.next(), "entity tag")?;
            let parametric = self.int(f.next(), "parametric flag")?;
            let n = self.count(f.next(), "number of nodes in the block")?;
            self.no_more(f, "the node block header")?;
            let n_param = self.parametric_count(dim, parametric)?;
            self.check_count(n, 4, "nodes in a block")?;
            let mut tags = Vec::with_capacity(n);
            for _ in 0..n {
                let mut f = self.fields("a node tag")?;
                tags.push(self.uint(f.next(), "node tag")?);
                self.no_more(f, "the node tag")?;
            }
            for tag in tags {
                let mut f = self.fields("a node coordinate line `x y z`")?;
                let p = self.point_ascii(&mut f)?;
                for _ in 0..n_param {
                    self.real(f.next(), "parametric coordinate")?;
                }
                self.no_more(f, "the node coordinates")?;
                self.add_node(table, tag, p)?;
            }
        }
        self.check_node_total(table, start, total)
    }

    fn check_node_total(&self, table: &NodeTable, start: usize, total: u64) -> Result<()> {
        let read = table.coords.len().saturating_sub(start);
        if u64::try_from(read).ok() == Some(total) {
            Ok(())
        } else {
            Err(self.err(format!(
                "the $Nodes header declares {total} nodes but its blocks hold {read}"
            )))
        }
    }

    /// MSH 4.1 binary `$Nodes`: as the ASCII layout, in binary ints, size_t's and doubles.
    fn nodes_v4_binary(&mut self, table: &mut NodeTable) -> Result<()> {
        let size_t = self.layout().size_t;
        let blocks = self.bin_count("the number of node blocks")?;
        let total = self.bin_size("the number of nodes")?;
        self.bin_size("the min node tag")?;
        self.bin_size("the max node tag")?;
        let block_header = size_t.saturating_add(12);
        self.check_count(blocks, block_header, "node blocks")?;
        let start = table.coords.len();
        for _ in 0..blocks {
            let dim = self.bin_i32("an entity dimension")?;
            self.bin_i32("an entity tag")?;
            let parametric = self.bin_i32("a parametric flag")?;
            let n = self.bin_count("the number of nodes in a block")?;
            let n_param = self.parametric_count(dim.into(), parametric.into())?;
            let record = size_t.saturating_add(8 * (3 + n_param));
            self.check_count(n, record, "nodes in a block")?;
            let mut tags = Vec::with_capacity(n);
            for _ in 0..n {
                tags.push(self.bin_size("a node tag")?);
            }
            for tag in tags {
                let mut p = [0.0; 3];
                for c in &mut p {
                    *c = self.bin_f64("a node coordinate")?;
                }
                if p.iter().any(|c| !c.is_finite()) {
                    return Err(self.err(format!("node {tag} has a non-finite coordinate")));
                }
                self.take(8 * n_param, "parametric coordinates")?;
                self.add_node(table, tag, p)?;
            }
        }
        self.check_node_total(table, start, total)
    }

    /// MSH 4.1 ASCII `$Elements`: blocks of one element type, one element per line.
    fn elements_v4_ascii(
        &mut self,
        table: &NodeTable,
        tets: &mut Tets,
        mesh: &mut RawMesh,
    ) -> Result<()> {
        let names = [
            "number of entity blocks",
            "number of elements",
            "min tag",
            "max tag",
        ];
        let [blocks, total, _, _] = self.header4("the $Elements header", names)?;
        let mut read: u64 = 0;
        for _ in 0..blocks {
            let mut f = self.fields("an element block header")?;
            let dim = self.int(f.next(), "entity dimension")?;
            let dim = u8::try_from(dim).unwrap_or(u8::MAX);
            let entity = self.int(f.next(), "entity tag")?;
            let entity = i32::try_from(entity)
                .map_err(|_| self.err(format!("entity tag {entity} is out of range")))?;
            let element_type = self.uint(f.next(), "element type")?;
            let n = self.uint(f.next(), "number of elements in the block")?;
            self.no_more(f, "the element block header")?;
            let tri = triangle_nodes(element_type);
            let kept = tet_nodes(element_type).or(tri);
            for _ in 0..n {
                let mut f = self.fields("an element line `tag node-tags...`")?;
                let tag = self.uint(f.next(), "element tag")?;
                if let Some(nn) = kept {
                    let g = Groups::Entity(dim, entity);
                    self.cell_ascii(table, tag, nn, tri.is_some(), f, tets, g)?;
                }
                if tet_nodes(element_type).is_none() {
                    mesh.skipped_cells = mesh.skipped_cells.saturating_add(1);
                }
            }
            read = read.saturating_add(n);
        }
        self.check_element_total(read, total)
    }

    fn check_element_total(&self, read: u64, total: u64) -> Result<()> {
        if read == total {
            Ok(())
        } else {
            Err(self.err(format!(
                "the $Elements header declares {total} elements but its blocks hold {read}"
            )))
        }
    }

    /// MSH 4.1 binary `$Elements`: per block, `(1 + nodes)` size_t's per element.
    fn elements_v4_binary(
        &mut self,
        table: &NodeTable,
        tets: &mut Tets,
        mesh: &mut RawMesh,
    ) -> Result<()> {
        let size_t = self.layout().size_t;
        let blocks = self.bin_count("the number of element blocks")?;
        let total = self.bin_size("the number of elements")?;
        self.bin_size("the min element tag")?;
        self.bin_size("the max element tag")?;
        self.check_count(blocks, size_t.saturating_add(12), "element blocks")?;
        let mut read: u64 = 0;
        for _ in 0..blocks {
            let dim = self.bin_i32("an entity dimension")?;
            let dim = u8::try_from(dim).unwrap_or(u8::MAX);
            let entity = self.bin_i32("an entity tag")?;
            let element_type = self.bin_i32("an element type")?;
            let n = self.bin_count("the number of elements in a block")?;
            let per_element = u64::try_from(element_type)
                .ok()
                .and_then(nodes_per_element)
                .ok_or_else(|| {
                    self.err(format!(
                        "element type {element_type} is not a fixed-size Gmsh type known to this \
                         reader, so its binary records cannot be stepped over"
                    ))
                })?;
            let record = size_t.saturating_mul(per_element.saturating_add(1));
            self.check_count(n, record, "elements in a block")?;
            let ty = u64::try_from(element_type).ok();
            let tet = ty.and_then(tet_nodes);
            let triangle = ty.and_then(triangle_nodes);
            if let Some(nn) = tet.or(triangle) {
                for _ in 0..n {
                    let tag = self.bin_size("an element tag")?;
                    let mut tags = [0; 10];
                    for t in &mut tags[..nn] {
                        *t = self.bin_size("a node tag")?;
                    }
                    let mut nodes = [0; 10];
                    self.tet(table, tag, &tags[..nn], &mut nodes[..nn])?;
                    if tet.is_some() {
                        tets.push(tag, &nodes[..nn], Groups::Entity(dim, entity));
                    } else {
                        tets.push_triangle(tag, &nodes[..nn], Groups::Entity(dim, entity));
                    }
                }
                if triangle.is_some() {
                    mesh.skipped_cells = mesh.skipped_cells.saturating_add(n);
                }
            } else {
                // `check_count` has bounded n * record by the file size.
                self.take(n.saturating_mul(record), "elements")?;
                mesh.skipped_cells = mesh.skipped_cells.saturating_add(n);
            }
            read = read.saturating_add(u64::try_from(n).unwrap_or(u64::MAX));
        }
        self.check_element_total(read, total)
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

/// At most 40 characters of `s`, for quoting file content in messages.
fn shorten(s: &str) -> String {
    const MAX: usize = 40;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        let head: String = s.chars().take(MAX).collect();
        format!("{head}...")
    }
}

#[cfg(test)]
pub(crate) mod tests;
