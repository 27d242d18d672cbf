//! VTK XML (.vtu + .pvd) export for ParaView.
//!
//! [`write_vtu`] writes one mesh state as a VTK XML `UnstructuredGrid`
//! (`.vtu`) through the `vtkio` crate (its data model and XML writer:
//! inline base64 binary arrays, `UInt64` headers, no compression, so
//! values round-trip exactly); [`write_pvd`] writes a `.pvd` collection that
//! lists such files with their times, for ParaView's time slider. The `.pvd`
//! is written here: `vtkio` has no `Collection` file type.
//!
//! Conventions:
//! * Points are the **reference** node positions (m), padded with `z = 0`
//!   for 2D meshes.
//! * When current positions `x` are given, the point data `displacement`
//!   `u = x − X` (m) is written, so ParaView's *Warp By Vector* filter (scale
//!   1) shows the deformed shape.
//! * Cells are `VTK_TRIANGLE` (5) in 2D and `VTK_TETRA` (10) in 3D, with the
//!   mesh's node order; the element's region id is always written as the
//!   `Int64` cell data `region`.
//! * 2-component vectors are padded to 3 components (z = 0) so that ParaView
//!   treats them as vectors.
//! * Everything is checked (lengths, finite values, distinct names) before
//!   anything is written, and files are written whole or not at all (temp
//!   file in the same folder, then rename).

use crate::mesh::Mesh;
use nalgebra::{SVector, Vector2, Vector3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

/// VTK cell type of a linear triangle.
pub const VTK_TRIANGLE: u8 = 5;
/// VTK cell type of a linear tetrahedron.
pub const VTK_TETRA: u8 = 10;

/// A per-node or per-element data array.
#[derive(Debug, Clone, Copy)]
pub enum Field<'a> {
    /// One value per item.
    Scalar(&'a [f64]),
    /// One 2-vector per item, written with a zero third component.
    Vector2(&'a [Vector2<f64>]),
    /// One 3-vector per item.
    Vector3(&'a [Vector3<f64>]),
    /// `n_components` values per item, item-major (`values.len() =
    /// n_components × items`), e.g. 3 for 2D stress `(σxx, σyy, σxy)`.
    Components {
        n_components: usize,
        values: &'a [f64],
    },
}

/// Per-node data (one entry per mesh node).
pub type PointField<'a> = Field<'a>;
/// Per-element data (one entry per mesh element).
pub type CellField<'a> = Field<'a>;

impl Field<'_> {
    /// Components written per item.
    fn components(&self) -> usize {
        match self {
            Field::Scalar(_) => 1,
            Field::Vector2(_) | Field::Vector3(_) => 3,
            Field::Components { n_components, .. } => *n_components,
        }
    }

    /// Number of items, or `None` when `values.len()` is not a multiple of
    /// `n_components` (or `n_components` is 0).
    fn items(&self) -> Option<usize> {
        match self {
            Field::Scalar(v) => Some(v.len()),
            Field::Vector2(v) => Some(v.len()),
            Field::Vector3(v) => Some(v.len()),
            Field::Components {
                n_components,
                values,
            } => {
                if *n_components == 0 || values.len() % n_components != 0 {
                    None
                } else {
                    Some(values.len() / n_components)
                }
            }
        }
    }

    /// Written values, item-major.
    fn values(&self) -> Vec<f64> {
        match self {
            Field::Scalar(v) => v.to_vec(),
            Field::Vector2(v) => v.iter().flat_map(|p| [p.x, p.y, 0.0]).collect(),
            Field::Vector3(v) => v.iter().flat_map(|p| [p.x, p.y, p.z]).collect(),
            Field::Components { values, .. } => values.to_vec(),
        }
    }
}

/// Errors writing VTK files.
#[derive(Debug, thiserror::Error)]
pub enum VtkError {
    #[error("cannot write {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {what} has {found} entries, expected {expected}", path.display())]
    Length {
        path: PathBuf,
        what: String,
        expected: usize,
        found: usize,
    },
    #[error("{}: {what}: entry {index} is not finite ({value}); VTK readers expect finite numbers", path.display())]
    NonFinite {
        path: PathBuf,
        what: String,
        index: usize,
        value: f64,
    },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("{}: the VTK XML encoder failed: {message}", path.display())]
    Encode { path: PathBuf, message: String },
}

/// Writes `mesh` as a VTK XML UnstructuredGrid (`.vtu`, ASCII).
///
/// * `positions`: current node positions `x` (m), one per node; when given,
///   point data `displacement = x − X` is written (X = `mesh.nodes`).
/// * `point_data`: named arrays with one entry per node.
/// * `cell_data`: named arrays with one entry per element; `region` (the
///   mesh's region ids) is always added.
///
/// Names must be non-empty and distinct (`displacement` and `region` are
/// taken). Values must be finite. Only `D` = 2 and 3 are supported.
pub fn write_vtu<const D: usize>(
    path: &Path,
    mesh: &Mesh<D>,
    positions: Option<&[SVector<f64, D>]>,
    point_data: &[(&str, PointField)],
    cell_data: &[(&str, CellField)],
) -> Result<(), VtkError> {
    let invalid = |message: String| VtkError::Invalid {
        path: path.to_path_buf(),
        message,
    };
    let cell_type = match D {
        2 => CellType::Triangle,
        3 => CellType::Tetra,
        _ => {
            return Err(invalid(format!(
                "{D}D meshes cannot be written (2D or 3D only)"
            )))
        }
    };
    let n_points = mesh.n_nodes();
    let n_cells = mesh.n_elements();
    let k = D + 1;
    if mesh.elements.len() != n_cells * k {
        return Err(invalid(format!(
            "connectivity length {} is not a multiple of {k}",
            mesh.elements.len()
        )));
    }
    if let Some(&bad) = mesh.elements.iter().find(|&&n| n >= n_points) {
        return Err(invalid(format!(
            "connectivity refers to node {bad}, but the mesh has {n_points} nodes"
        )));
    }
    if mesh.regions.len() != n_cells {
        return Err(VtkError::Length {
            path: path.to_path_buf(),
            what: "mesh regions".into(),
            expected: n_cells,
            found: mesh.regions.len(),
        });
    }

    // Collect and check all arrays before writing anything.
    let pad = |v: &SVector<f64, D>| {
        let mut p = [0.0; 3];
        for (c, &x) in p.iter_mut().zip(v.iter()) {
            *c = x;
        }
        p
    };
    let points: Vec<f64> = mesh.nodes.iter().flat_map(pad).collect();
    check_finite(path, "point coordinates", &points)?;

    let mut names: Vec<&str> = Vec::new();
    let mut point_arrays: Vec<(String, usize, Vec<f64>)> = Vec::new();
    if let Some(x) = positions {
        if x.len() != n_points {
            return Err(VtkError::Length {
                path: path.to_path_buf(),
                what: "current positions".into(),
                expected: n_points,
                found: x.len(),
            });
        }
        let u: Vec<f64> = x
            .iter()
            .zip(&mesh.nodes)
            .flat_map(|(x, x0)| pad(&(x - x0)))
            .collect();
        check_finite(path, "current positions", &u)?;
        names.push("displacement");
        point_arrays.push(("displacement".into(), 3, u));
    }
    for (name, field) in point_data {
        check_name(path, name, &mut names)?;
        let values = field_values(path, "point data", name, field, n_points)?;
        point_arrays.push((name.to_string(), field.components(), values));
    }
    names.push("region");
    let mut cell_arrays: Vec<(String, usize, Vec<f64>)> = Vec::new();
    for (name, field) in cell_data {
        check_name(path, name, &mut names)?;
        let values = field_values(path, "cell data", name, field, n_cells)?;
        cell_arrays.push((name.to_string(), field.components(), values));
    }

    let array = |name: &str, n_components: usize, values: Vec<f64>| {
        if n_components == 3 {
            Attribute::vectors(name).with_data(values)
        } else {
            Attribute::generic(name, n_components as u32).with_data(values)
        }
    };
    let mut point = Vec::with_capacity(point_arrays.len());
    for (name, nc, values) in point_arrays {
        point.push(array(&name, nc, values));
    }
    let mut cell = Vec::with_capacity(cell_arrays.len() + 1);
    cell.push(
        Attribute::scalars("region", 1)
            .with_data(mesh.regions.iter().map(|&r| r as i64).collect::<Vec<i64>>()),
    );
    for (name, nc, values) in cell_arrays {
        cell.push(array(&name, nc, values));
    }
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity: mesh.elements.iter().map(|&n| n as u64).collect(),
                    offsets: (1..=n_cells).map(|c| (c * k) as u64).collect(),
                },
                types: vec![cell_type; n_cells],
            },
            data: Attributes { point, cell },
        }),
    };
    let mut bytes = Vec::with_capacity(32 * (n_points + n_cells) + 1024);
    vtk.write_xml(&mut bytes).map_err(|e| VtkError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// Writes a ParaView collection (`.pvd`) of `(time in s, file)` entries, in
/// the given order, as `<DataSet timestep="t" part="0" file="..."/>`.
///
/// File paths are written as given; relative paths are resolved by ParaView
/// against the folder of the `.pvd` file, so pass paths relative to it.
/// Times must be finite; paths must be valid UTF-8.
pub fn write_pvd(path: &Path, entries: &[(f64, PathBuf)]) -> Result<(), VtkError> {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
    s.push_str("  <Collection>\n");
    for (i, (t, file)) in entries.iter().enumerate() {
        if !t.is_finite() {
            return Err(VtkError::NonFinite {
                path: path.to_path_buf(),
                what: "time steps".into(),
                index: i,
                value: *t,
            });
        }
        let f = file.to_str().ok_or_else(|| VtkError::Invalid {
            path: path.to_path_buf(),
            message: format!("entry {i}: file name {} is not valid UTF-8", file.display()),
        })?;
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
            fmt_f64(*t),
            escape(f)
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

fn check_name<'a>(path: &Path, name: &'a str, names: &mut Vec<&'a str>) -> Result<(), VtkError> {
    if name.trim().is_empty() {
        return Err(VtkError::Invalid {
            path: path.to_path_buf(),
            message: "a data array has an empty name".into(),
        });
    }
    if names.contains(&name) {
        return Err(VtkError::Invalid {
            path: path.to_path_buf(),
            message: format!("data array name '{name}' is used twice (or is reserved)"),
        });
    }
    names.push(name);
    Ok(())
}

fn field_values(
    path: &Path,
    kind: &str,
    name: &str,
    field: &Field,
    expected: usize,
) -> Result<Vec<f64>, VtkError> {
    let what = format!("{kind} '{name}'");
    let items = field.items().ok_or_else(|| VtkError::Invalid {
        path: path.to_path_buf(),
        message: format!("{what}: value count is not a positive multiple of the component count"),
    })?;
    if items != expected {
        return Err(VtkError::Length {
            path: path.to_path_buf(),
            what,
            expected,
            found: items,
        });
    }
    let values = field.values();
    check_finite(path, &what, &values)?;
    Ok(values)
}

fn check_finite(path: &Path, what: &str, values: &[f64]) -> Result<(), VtkError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(VtkError::NonFinite {
            path: path.to_path_buf(),
            what: what.to_string(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Shortest round-trip decimal in exponent form (`1.5e-3`), which VTK's
/// ASCII reader parses; plain `{}` would print `1e-300` with 300 digits.
fn fmt_f64(v: f64) -> String {
    format!("{v:e}")
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

/// Writes `bytes` to a temporary file next to `path`, then renames it over
/// `path`, so `path` is either the old file or the complete new one.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), VtkError> {
    if path.file_name().is_none() {
        return Err(VtkError::Invalid {
            path: path.to_path_buf(),
            message: "output path has no file name".into(),
        });
    }
    super::atomic::write_file_atomic(path, bytes).map_err(|source| VtkError::Io {
        path: path.to_path_buf(),
        source,
    })
}
