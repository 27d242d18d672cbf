//! Gmsh MSH 4.1 import (ASCII and binary).
//!
//! [`load_msh3`] reads linear tetrahedra (Gmsh element type 4) into a
//! [`Mesh<3>`]; [`load_msh2`] reads linear triangles (type 2) of a planar
//! mesh (constant z) into a [`Mesh<2>`]. Other element types (lines, points,
//! the faces of a 3D mesh) are read only for the physical groups.
//!
//! The parser is written here rather than taken from the `mshio` crate
//! (0.4, nom 5): `mshio` ignores `$PhysicalNames` and its errors carry no
//! line numbers.
//!
//! # What is read
//! * `$MeshFormat`: version 4.1 only; file type 0 (ASCII) or 1 (binary,
//!   either endianness, detected from the integer `1` Gmsh writes after the
//!   header line); `size_t` of 4 or 8 bytes.
//! * `$PhysicalNames`: `(dimension, tag) → name`. A physical group without a
//!   name is called `physical_<dim>_<tag>`.
//! * `$Entities`: the physical tags of every point, curve, surface and
//!   volume.
//! * `$Nodes`, `$Elements`. Every other section is skipped;
//!   `$PartitionedEntities` (partitioned meshes) is rejected.
//!
//! # What is built
//! * Nodes: those used by at least one tetrahedron (3D) or triangle (2D),
//!   renumbered `0..n` in the order they appear in `$Nodes`.
//! * Elements: the tetrahedra (triangles) in file order. An element of
//!   negative signed measure (thesis Eq. 3.32 in 3D, `Δ` of Eq. 3.8 in 2D)
//!   is flipped by swapping its last two nodes.
//! * Node sets: for every physical group name, the union of the nodes of all
//!   elements (any dimension: volumes, surfaces, curves, points) of every
//!   entity tagged with a physical group of that name, restricted to the
//!   nodes of the mesh. Groups of the same name in different dimensions
//!   merge.
//! * Regions: an element's region is the first physical group of its
//!   volume (3D) or surface (2D) entity. Region ids are numbered in the order
//!   of first appearance over the elements; the returned name list gives the
//!   name of each id. Elements of an entity without a physical group of that
//!   dimension (only present when Gmsh saves all elements) get the region
//!   named `unassigned`.
//!
//! # Errors
//! Every error names the file; parse errors also name the section and the
//! line (ASCII files) or byte offset (binary files) and say what was
//! expected. A truncated or garbled file never panics.

use super::{signed_measure, Mesh, MeshError};
use nalgebra::SVector;
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a mesh file a parse error occurred.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileLocation {
    /// 1-based line of an ASCII file.
    Line { section: String, line: usize },
    /// 0-based byte offset in a binary file.
    Byte { section: String, offset: usize },
}

impl fmt::Display for FileLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FileLocation::Line { section, line } => write!(f, "section {section}, line {line}"),
            FileLocation::Byte { section, offset } => {
                write!(f, "section {section}, byte offset {offset}")
            }
        }
    }
}

/// Errors reading a mesh file.
#[derive(Debug, thiserror::Error)]
pub enum MeshFileError {
    #[error("cannot read mesh file {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {location}: expected {expected}, found {found}", path.display())]
    Parse {
        path: PathBuf,
        location: FileLocation,
        expected: String,
        found: String,
    },
    #[error("{}: {message}", path.display())]
    Content { path: PathBuf, message: String },
    #[error("{}: the mesh read is not valid: {source}", path.display())]
    Mesh { path: PathBuf, source: MeshError },
}

/// Loads a tetrahedral mesh (Gmsh element type 4) from an MSH 4.1 file,
/// ASCII or binary. Returns the mesh and the region names (index = region
/// id in [`Mesh::regions`]). See the module docs for what is read.
pub fn load_msh3(path: impl AsRef<Path>) -> Result<(Mesh<3>, Vec<String>), MeshFileError> {
    let path = path.as_ref();
    let data = read(path)?;
    let raw = parse(path, &data)?;
    build::<3>(path, &data, &raw)
}

/// Loads a planar triangle mesh (Gmsh element type 2) from an MSH 4.1 file,
/// ASCII or binary. The z coordinate must be constant (within `1e-9` of the
/// mesh size) and is dropped. Returns the mesh and the region names.
pub fn load_msh2(path: impl AsRef<Path>) -> Result<(Mesh<2>, Vec<String>), MeshFileError> {
    let path = path.as_ref();
    let data = read(path)?;
    let raw = parse(path, &data)?;
    build::<2>(path, &data, &raw)
}

/// Parses MSH 4.1 bytes (`path` only names the source in errors) into a
/// tetrahedral mesh; like [`load_msh3`] without the file read.
pub fn parse_msh3(path: &Path, data: &[u8]) -> Result<(Mesh<3>, Vec<String>), MeshFileError> {
    let raw = parse(path, data)?;
    build::<3>(path, data, &raw)
}

/// Parses MSH 4.1 bytes into a planar triangle mesh; like [`load_msh2`]
/// without the file read.
pub fn parse_msh2(path: &Path, data: &[u8]) -> Result<(Mesh<2>, Vec<String>), MeshFileError> {
    let raw = parse(path, data)?;
    build::<2>(path, data, &raw)
}

fn read(path: &Path) -> Result<Vec<u8>, MeshFileError> {
    std::fs::read(path).map_err(|source| MeshFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

// ---------------------------------------------------------------------------
// Raw file content
// ---------------------------------------------------------------------------

/// One element block of `$Elements`.
struct ElementBlock {
    entity_dim: i32,
    entity_tag: i32,
    element_type: i32,
    /// Node tags, `nodes_per_element` per element.
    nodes: Vec<u64>,
    nodes_per_element: usize,
    /// Byte position of the block header (for error messages).
    pos: usize,
}

#[derive(Default)]
struct RawMsh {
    binary: bool,
    physical_names: HashMap<(i32, i32), String>,
    /// `(dim, entity tag) → physical tags`.
    entity_physicals: HashMap<(i32, i32), Vec<i32>>,
    /// Node tags in file order and their coordinates.
    node_tags: Vec<u64>,
    coords: Vec<[f64; 3]>,
    blocks: Vec<ElementBlock>,
    has_nodes: bool,
    has_elements: bool,
}

/// Number of nodes of a Gmsh element type (`None` when unknown).
fn nodes_per_element(element_type: i32) -> Option<usize> {
    Some(match element_type {
        1 => 2,
        2 => 3,
        3 => 4,
        4 => 4,
        5 => 8,
        6 => 6,
        7 => 5,
        8 => 3,
        9 => 6,
        10 => 9,
        11 => 10,
        12 => 27,
        13 => 18,
        14 => 14,
        15 => 1,
        16 => 8,
        17 => 20,
        18 => 15,
        19 => 13,
        20 => 9,
        21 => 10,
        22 => 12,
        23 => 15,
        24 => 15,
        25 => 21,
        26 => 4,
        27 => 5,
        28 => 6,
        29 => 20,
        30 => 35,
        31 => 56,
        92 => 64,
        93 => 125,
        _ => return None,
    })
}

// ---------------------------------------------------------------------------
// Low-level reader
// ---------------------------------------------------------------------------

struct Reader<'a> {
    path: &'a Path,
    data: &'a [u8],
    pos: usize,
    section: String,
    binary: bool,
    big_endian: bool,
    size_t: usize,
}

/// Line (ASCII) or byte offset (binary) of byte `pos` of `data`.
fn location(data: &[u8], binary: bool, section: &str, pos: usize) -> FileLocation {
    let pos = pos.min(data.len());
    if binary {
        FileLocation::Byte {
            section: section.to_string(),
            offset: pos,
        }
    } else {
        let line = 1 + data[..pos].iter().filter(|&&b| b == b'\n').count();
        FileLocation::Line {
            section: section.to_string(),
            line,
        }
    }
}

fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | b'\x0b' | b'\x0c')
}

fn show(token: &[u8]) -> String {
    let s = String::from_utf8_lossy(token);
    let s: String = s.chars().take(40).collect();
    format!("'{}'", s.escape_default())
}

impl<'a> Reader<'a> {
    fn new(path: &'a Path, data: &'a [u8]) -> Self {
        Self {
            path,
            data,
            pos: 0,
            section: "(file start)".to_string(),
            binary: false,
            big_endian: false,
            size_t: 8,
        }
    }

    fn location(&self, pos: usize) -> FileLocation {
        location(self.data, self.binary, &self.section, pos)
    }

    fn err_at(
        &self,
        pos: usize,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> MeshFileError {
        MeshFileError::Parse {
            path: self.path.to_path_buf(),
            location: self.location(pos),
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// Position of the next value (after whitespace in ASCII mode), for
    /// error locations.
    fn mark(&mut self) -> usize {
        if !self.binary {
            self.skip_space();
        }
        self.pos
    }

    fn skip_space(&mut self) {
        while self.pos < self.data.len() && is_space(self.data[self.pos]) {
            self.pos += 1;
        }
    }

    /// Next whitespace-delimited token and its start, or an error naming
    /// `what` at the end of the file.
    fn token(&mut self, what: &str) -> Result<(&'a [u8], usize), MeshFileError> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.data.len() && !is_space(self.data[self.pos]) {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.err_at(start, what, "end of file"));
        }
        Ok((&self.data[start..self.pos], start))
    }

    fn ascii_parse<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, MeshFileError> {
        let (tok, start) = self.token(what)?;
        std::str::from_utf8(tok)
            .ok()
            .and_then(|s| s.parse::<T>().ok())
            .ok_or_else(|| self.err_at(start, what, show(tok)))
    }

    fn bytes(&mut self, n: usize, what: &str) -> Result<&'a [u8], MeshFileError> {
        let start = self.pos;
        match start.checked_add(n) {
            Some(end) if end <= self.data.len() => {
                self.pos = end;
                Ok(&self.data[start..end])
            }
            _ => Err(self.err_at(
                start,
                format!("{what} ({n} bytes)"),
                format!(
                    "end of file after {} bytes",
                    self.data.len() - start.min(self.data.len())
                ),
            )),
        }
    }

    fn bin_uint(&mut self, n: usize, what: &str) -> Result<u64, MeshFileError> {
        let b = self.bytes(n, what)?;
        let mut v: u64 = 0;
        if self.big_endian {
            for &x in b {
                v = (v << 8) | x as u64;
            }
        } else {
            for &x in b.iter().rev() {
                v = (v << 8) | x as u64;
            }
        }
        Ok(v)
    }

    /// A `size_t` value (ASCII integer or binary of `size_t` bytes).
    fn size(&mut self, what: &str) -> Result<u64, MeshFileError> {
        if self.binary {
            self.bin_uint(self.size_t, what)
        } else {
            self.ascii_parse::<u64>(&format!("{what} (non-negative integer)"))
        }
    }

    /// A `size_t` count that must fit in memory: at most `remaining bytes /
    /// min_bytes_each` (a garbled count must not trigger a huge allocation).
    fn count(&mut self, what: &str, min_bytes_each: usize) -> Result<usize, MeshFileError> {
        let start = self.mark();
        let v = self.size(what)?;
        let remaining = self.data.len().saturating_sub(self.pos);
        let max = remaining / min_bytes_each.max(1);
        if v > max as u64 {
            return Err(self.err_at(
                start,
                format!("{what} of at most {max} (the rest of the file is too short for more)"),
                v.to_string(),
            ));
        }
        Ok(v as usize)
    }

    /// An `int` value (ASCII or 4-byte binary).
    fn int(&mut self, what: &str) -> Result<i32, MeshFileError> {
        if self.binary {
            let v = self.bin_uint(4, what)? as u32;
            Ok(v as i32)
        } else {
            self.ascii_parse::<i32>(&format!("{what} (integer)"))
        }
    }

    /// A `double` value (ASCII or 8-byte binary), finite.
    fn double(&mut self, what: &str) -> Result<f64, MeshFileError> {
        let start = self.mark();
        let v = if self.binary {
            f64::from_bits(self.bin_uint(8, what)?)
        } else {
            self.ascii_parse::<f64>(&format!("{what} (number)"))?
        };
        if !v.is_finite() {
            return Err(self.err_at(start, format!("{what} (finite number)"), v.to_string()));
        }
        Ok(v)
    }

    /// Expects the ASCII token `word`.
    fn expect(&mut self, word: &str) -> Result<(), MeshFileError> {
        let (tok, start) = self.token(word)?;
        if tok != word.as_bytes() {
            return Err(self.err_at(start, word, show(tok)));
        }
        Ok(())
    }

    /// Consumes the rest of a header line (spaces, `\r`) and its `\n`, so
    /// that binary data starts exactly after it.
    fn end_of_line(&mut self) -> Result<(), MeshFileError> {
        while self.pos < self.data.len() && matches!(self.data[self.pos], b' ' | b'\t' | b'\r') {
            self.pos += 1;
        }
        match self.data.get(self.pos) {
            Some(b'\n') => {
                self.pos += 1;
                Ok(())
            }
            Some(_) => {
                let end = (self.pos + 20).min(self.data.len());
                Err(self.err_at(self.pos, "end of line", show(&self.data[self.pos..end])))
            }
            None => Err(self.err_at(self.pos, "end of line", "end of file")),
        }
    }

    /// Rest of the current line (without the `\n`), consumed.
    fn rest_of_line(&mut self) -> &'a [u8] {
        let start = self.pos;
        while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
            self.pos += 1;
        }
        let line = &self.data[start..self.pos];
        if self.pos < self.data.len() {
            self.pos += 1;
        }
        line
    }
}

// ---------------------------------------------------------------------------
// Sections
// ---------------------------------------------------------------------------

fn parse(path: &Path, data: &[u8]) -> Result<RawMsh, MeshFileError> {
    let mut r = Reader::new(path, data);
    let mut raw = RawMsh::default();
    let mut has_format = false;
    loop {
        r.skip_space();
        if r.pos >= data.len() {
            break;
        }
        r.section = "(between sections)".to_string();
        let (tok, start) = r.token("a section header like $Nodes")?;
        if !has_format && tok != b"$MeshFormat" {
            return Err(r.err_at(
                start,
                "$MeshFormat as the first line of a Gmsh MSH file",
                show(tok),
            ));
        }
        if tok.first() != Some(&b'$') || tok.starts_with(b"$End") {
            return Err(r.err_at(start, "a section header like $Nodes", show(tok)));
        }
        let name = String::from_utf8_lossy(&tok[1..]).into_owned();
        r.section = format!("${name}");
        match name.as_str() {
            "MeshFormat" => {
                if has_format {
                    return Err(r.err_at(start, "a single $MeshFormat section", "a second one"));
                }
                mesh_format(&mut r)?;
                has_format = true;
                raw.binary = r.binary;
            }
            "PhysicalNames" => physical_names(&mut r, &mut raw)?,
            "Entities" => {
                r.end_of_line()?;
                entities(&mut r, &mut raw)?;
            }
            "PartitionedEntities" => {
                return Err(MeshFileError::Content {
                    path: path.to_path_buf(),
                    message: "partitioned meshes ($PartitionedEntities) are not supported; \
                              save the mesh without partitions"
                        .to_string(),
                })
            }
            "Nodes" => {
                r.end_of_line()?;
                nodes(&mut r, &mut raw)?;
                raw.has_nodes = true;
            }
            "Elements" => {
                r.end_of_line()?;
                elements(&mut r, &mut raw)?;
                raw.has_elements = true;
            }
            _ => {
                // Skip an unknown section up to its end marker.
                let end = format!("$End{name}");
                let hay = &data[r.pos..];
                match hay.windows(end.len()).position(|w| w == end.as_bytes()) {
                    Some(p) => r.pos += p,
                    None => return Err(r.err_at(data.len(), end, "end of file")),
                }
            }
        }
        r.expect(&format!("$End{name}"))?;
    }
    if !has_format {
        return Err(MeshFileError::Content {
            path: path.to_path_buf(),
            message: "not a Gmsh MSH file: expected a $MeshFormat section, found an empty file"
                .to_string(),
        });
    }
    for (have, sec) in [(raw.has_nodes, "$Nodes"), (raw.has_elements, "$Elements")] {
        if !have {
            return Err(MeshFileError::Content {
                path: path.to_path_buf(),
                message: format!("expected a {sec} section, found none"),
            });
        }
    }
    Ok(raw)
}

fn mesh_format(r: &mut Reader) -> Result<(), MeshFileError> {
    let (tok, start) = r.token("MSH version 4.1")?;
    if tok != b"4.1" {
        return Err(r.err_at(
            start,
            "MSH version 4.1 (re-export with `gmsh ... -format msh41`)",
            show(tok),
        ));
    }
    let ft_start = r.pos;
    let file_type = r.ascii_parse::<i32>("file type (0 = ASCII, 1 = binary)")?;
    let ds_start = r.pos;
    let data_size = r.ascii_parse::<usize>("data size (4 or 8)")?;
    if data_size != 4 && data_size != 8 {
        return Err(r.err_at(
            ds_start,
            "data size (size of size_t) 4 or 8",
            data_size.to_string(),
        ));
    }
    r.size_t = data_size;
    match file_type {
        0 => {}
        1 => {
            r.end_of_line()?;
            r.binary = true;
            let b = r.bytes(4, "the binary integer 1 (endianness check)")?;
            let b = [b[0], b[1], b[2], b[3]];
            if u32::from_le_bytes(b) == 1 {
                r.big_endian = false;
            } else if u32::from_be_bytes(b) == 1 {
                r.big_endian = true;
            } else {
                return Err(r.err_at(
                    r.pos - 4,
                    "the binary integer 1 (endianness check)",
                    format!("bytes {b:02x?}"),
                ));
            }
        }
        other => {
            return Err(r.err_at(
                ft_start,
                "file type 0 (ASCII) or 1 (binary)",
                other.to_string(),
            ))
        }
    }
    Ok(())
}

fn physical_names(r: &mut Reader, raw: &mut RawMsh) -> Result<(), MeshFileError> {
    // Always ASCII, even in binary files (whose errors still give byte
    // offsets).
    let n = r.ascii_parse::<usize>("number of physical names (non-negative integer)")?;
    for _ in 0..n {
        let dim = r.ascii_parse::<i32>("physical group dimension (integer 0..3)")?;
        let tag = r.ascii_parse::<i32>("physical group tag (integer)")?;
        r.skip_space();
        let start = r.pos;
        let line = r.rest_of_line();
        let line = std::str::from_utf8(line)
            .map_err(|_| r.err_at(start, "a quoted physical group name (UTF-8)", show(line)))?;
        let line = line.trim_end();
        let name = line
            .strip_prefix('"')
            .and_then(|s| s.strip_suffix('"'))
            .ok_or_else(|| {
                r.err_at(
                    start,
                    "a physical group name in double quotes",
                    show(line.as_bytes()),
                )
            })?;
        raw.physical_names.insert((dim, tag), name.to_string());
    }
    Ok(())
}

fn entities(r: &mut Reader, raw: &mut RawMsh) -> Result<(), MeshFileError> {
    let counts = [
        r.size("number of point entities")?,
        r.size("number of curve entities")?,
        r.size("number of surface entities")?,
        r.size("number of volume entities")?,
    ];
    let names = ["point", "curve", "surface", "volume"];
    for (dim, &n) in counts.iter().enumerate() {
        let what = names[dim];
        for _ in 0..n {
            // Each entity takes at least a few bytes: bound the loop.
            if r.pos >= r.data.len() {
                return Err(r.err_at(r.pos, format!("{what} entity"), "end of file"));
            }
            let tag = r.int(&format!("{what} entity tag"))?;
            let n_coords = if dim == 0 { 3 } else { 6 };
            for _ in 0..n_coords {
                r.double(&format!("{what} entity {tag} coordinate"))?;
            }
            let np = r.count(
                &format!("number of physical tags of {what} entity {tag}"),
                2,
            )?;
            let mut phys = Vec::with_capacity(np);
            for _ in 0..np {
                phys.push(r.int(&format!("physical tag of {what} entity {tag}"))?);
            }
            if dim > 0 {
                let nb = r.count(
                    &format!("number of bounding entities of {what} entity {tag}"),
                    1,
                )?;
                for _ in 0..nb {
                    r.int(&format!("bounding entity tag of {what} entity {tag}"))?;
                }
            }
            raw.entity_physicals.insert((dim as i32, tag), phys);
        }
    }
    Ok(())
}

fn nodes(r: &mut Reader, raw: &mut RawMsh) -> Result<(), MeshFileError> {
    let n_blocks = r.count("number of node blocks", 1)?;
    let total_pos = r.mark();
    let n_total = r.count("total number of nodes", 8)?;
    r.size("minimum node tag")?;
    r.size("maximum node tag")?;
    raw.node_tags.reserve(n_total);
    raw.coords.reserve(n_total);
    for b in 0..n_blocks {
        let dim = r.int(&format!("entity dimension of node block {b}"))?;
        r.int(&format!("entity tag of node block {b}"))?;
        let par_pos = r.mark();
        let parametric = r.int(&format!("parametric flag (0 or 1) of node block {b}"))?;
        if parametric != 0 && parametric != 1 {
            return Err(r.err_at(par_pos, "parametric flag 0 or 1", parametric.to_string()));
        }
        if !(0..=3).contains(&dim) {
            return Err(r.err_at(par_pos, "entity dimension 0..3", dim.to_string()));
        }
        let n = r.count(&format!("number of nodes in node block {b}"), 2)?;
        let n_par = if parametric == 1 { dim as usize } else { 0 };
        let mut tags = Vec::with_capacity(n);
        for _ in 0..n {
            tags.push(r.size(&format!("node tag in node block {b}"))?);
        }
        for &tag in &tags {
            let x = r.double(&format!("x coordinate of node {tag}"))?;
            let y = r.double(&format!("y coordinate of node {tag}"))?;
            let z = r.double(&format!("z coordinate of node {tag}"))?;
            for _ in 0..n_par {
                r.double(&format!("parametric coordinate of node {tag}"))?;
            }
            raw.coords.push([x, y, z]);
        }
        raw.node_tags.extend(tags);
    }
    if raw.node_tags.len() != n_total {
        return Err(r.err_at(
            total_pos,
            format!(
                "total number of nodes = {} (the sum over the blocks)",
                raw.node_tags.len()
            ),
            n_total.to_string(),
        ));
    }
    Ok(())
}

fn elements(r: &mut Reader, raw: &mut RawMsh) -> Result<(), MeshFileError> {
    let n_blocks = r.count("number of element blocks", 1)?;
    let total_pos = r.mark();
    let n_total = r.count("total number of elements", 1)?;
    r.size("minimum element tag")?;
    r.size("maximum element tag")?;
    let mut counted = 0usize;
    for b in 0..n_blocks {
        let pos = r.mark();
        let entity_dim = r.int(&format!("entity dimension of element block {b}"))?;
        let entity_tag = r.int(&format!("entity tag of element block {b}"))?;
        let type_pos = r.mark();
        let element_type = r.int(&format!("element type of element block {b}"))?;
        let npe = nodes_per_element(element_type).ok_or_else(|| {
            r.err_at(
                type_pos,
                "a Gmsh element type (1..31, 92, 93)",
                element_type.to_string(),
            )
        })?;
        let n = r.count(
            &format!("number of elements in element block {b}"),
            2 * (npe + 1),
        )?;
        let mut nodes = Vec::with_capacity(n * npe);
        for _ in 0..n {
            r.size(&format!("element tag in element block {b}"))?;
            for _ in 0..npe {
                nodes.push(r.size(&format!(
                    "node tag of an element of type {element_type} ({npe} nodes) in element block {b}"
                ))?);
            }
        }
        counted += n;
        raw.blocks.push(ElementBlock {
            entity_dim,
            entity_tag,
            element_type,
            nodes,
            nodes_per_element: npe,
            pos,
        });
    }
    if counted != n_total {
        return Err(r.err_at(
            total_pos,
            format!("total number of elements = {counted} (the sum over the blocks)"),
            n_total.to_string(),
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Mesh assembly
// ---------------------------------------------------------------------------

fn build<const D: usize>(
    path: &Path,
    data: &[u8],
    raw: &RawMsh,
) -> Result<(Mesh<D>, Vec<String>), MeshFileError> {
    let content = |message: String| MeshFileError::Content {
        path: path.to_path_buf(),
        message,
    };
    let (main_type, main_name, alt_hint) = match D {
        2 => (
            2,
            "triangles (element type 2)",
            "use load_msh3 for tetrahedra",
        ),
        3 => (
            4,
            "tetrahedra (element type 4)",
            "use load_msh2 for a planar triangle mesh",
        ),
        _ => return Err(content(format!("{D}D meshes are not supported"))),
    };
    let mut tag_index: HashMap<u64, usize> = HashMap::with_capacity(raw.node_tags.len());
    for (i, &t) in raw.node_tags.iter().enumerate() {
        if tag_index.insert(t, i).is_some() {
            return Err(content(format!("node tag {t} appears twice in $Nodes")));
        }
    }
    let lookup = |b: &ElementBlock, t: u64| {
        tag_index
            .get(&t)
            .copied()
            .ok_or_else(|| MeshFileError::Parse {
                path: path.to_path_buf(),
                location: location(data, raw.binary, "$Elements", b.pos),
                expected: format!(
                    "node tags listed in $Nodes in the element block of entity ({}, {}), element type {}",
                    b.entity_dim, b.entity_tag, b.element_type
                ),
                found: format!("node tag {t}"),
            })
    };

    // Higher-order or other elements of the mesh dimension are not supported.
    for b in &raw.blocks {
        if b.entity_dim == D as i32 && b.element_type != main_type {
            return Err(content(format!(
                "found element type {} in a {D}D entity ({}); only linear {main_name} are supported",
                b.element_type, b.entity_tag
            )));
        }
    }
    if D == 2 && raw.blocks.iter().any(|b| b.element_type == 4) {
        return Err(content(format!(
            "the file holds tetrahedra, expected a planar triangle mesh; {alt_hint}"
        )));
    }

    // Physical group name of (dim, physical tag).
    let group_name = |dim: i32, tag: i32| {
        raw.physical_names
            .get(&(dim, tag))
            .cloned()
            .unwrap_or_else(|| format!("physical_{dim}_{tag}"))
    };

    // File node index -> mesh node id, in $Nodes order.
    let mut used = vec![false; raw.node_tags.len()];
    let mut n_main = 0usize;
    for b in raw.blocks.iter().filter(|b| b.element_type == main_type) {
        for &t in &b.nodes {
            used[lookup(b, t)?] = true;
        }
        n_main += b.nodes.len() / b.nodes_per_element;
    }
    if n_main == 0 {
        return Err(content(format!(
            "expected {main_name}, found none; {alt_hint}"
        )));
    }
    let mut new_id = vec![usize::MAX; raw.node_tags.len()];
    let mut nodes: Vec<SVector<f64, D>> = Vec::new();
    let mut zmin = f64::INFINITY;
    let mut zmax = f64::NEG_INFINITY;
    for (i, c) in raw.coords.iter().enumerate() {
        if used[i] {
            new_id[i] = nodes.len();
            let mut p = SVector::<f64, D>::zeros();
            for k in 0..D {
                p[k] = c[k];
            }
            nodes.push(p);
            zmin = zmin.min(c[2]);
            zmax = zmax.max(c[2]);
        }
    }
    if D == 2 {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &nodes {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let size = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        if zmax - zmin > 1e-9 * size {
            return Err(content(format!(
                "expected a planar mesh with constant z, found z from {zmin} to {zmax} m \
                 (mesh size {size:.3e} m)"
            )));
        }
    }

    // Elements, regions.
    let mut elements = Vec::with_capacity(n_main * (D + 1));
    let mut regions = Vec::with_capacity(n_main);
    let mut region_names: Vec<String> = Vec::new();
    let mut region_of_name: HashMap<String, usize> = HashMap::new();
    for b in raw.blocks.iter().filter(|b| b.element_type == main_type) {
        let name = raw
            .entity_physicals
            .get(&(D as i32, b.entity_tag))
            .and_then(|p| p.first())
            .map(|&t| group_name(D as i32, t))
            .unwrap_or_else(|| "unassigned".to_string());
        let region = *region_of_name.entry(name.clone()).or_insert_with(|| {
            region_names.push(name);
            region_names.len() - 1
        });
        for el in b.nodes.chunks_exact(D + 1) {
            let mut ids = [0usize; 4];
            for (a, &t) in el.iter().enumerate() {
                ids[a] = new_id[lookup(b, t)?];
            }
            let x: Vec<SVector<f64, D>> = ids[..=D].iter().map(|&n| nodes[n]).collect();
            if signed_measure(&x) < 0.0 {
                ids.swap(D - 1, D);
            }
            elements.extend_from_slice(&ids[..=D]);
            regions.push(region);
        }
    }

    // Node sets from physical groups of any dimension.
    let mut sets: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for b in &raw.blocks {
        let Some(phys) = raw.entity_physicals.get(&(b.entity_dim, b.entity_tag)) else {
            continue;
        };
        if phys.is_empty() {
            continue;
        }
        let mut ids = Vec::with_capacity(b.nodes.len());
        for &t in &b.nodes {
            let n = new_id[lookup(b, t)?];
            if n != usize::MAX {
                ids.push(n);
            }
        }
        for &p in phys {
            sets.entry(group_name(b.entity_dim, p))
                .or_default()
                .extend_from_slice(&ids);
        }
    }

    let mesh = Mesh {
        nodes,
        elements,
        regions,
        node_sets: BTreeMap::new(),
    };
    let mut mesh = mesh;
    for (name, ids) in sets {
        mesh.set_node_set(&name, ids);
    }
    mesh.validate().map_err(|source| MeshFileError::Mesh {
        path: path.to_path_buf(),
        source,
    })?;
    Ok((mesh, region_names))
}
