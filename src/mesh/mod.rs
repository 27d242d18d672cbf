//! Simplex meshes (triangles in 2D, tetrahedra in 3D) in the reference
//! configuration, with named node sets.
//!
//! A [`Mesh<D>`] stores node positions (m) and a flat connectivity array with
//! `D + 1` node ids per element. Elements are positively oriented: the signed
//! area (2D, thesis Eq. 3.8's `Δ`) or signed volume (3D, Eq. 3.32/3.33) is
//! positive. [`Mesh::validate`] rejects out-of-range ids, repeated ids and
//! degenerate or inverted elements.

pub mod box3d;
pub mod gmsh;
pub mod polygon;
mod simplex;
pub mod structured;

pub use simplex::{det, inverse, signed_measure, simplex_gradients, SimplexGeometry};

use nalgebra::SVector;
use std::collections::BTreeMap;

/// Errors in mesh construction or validation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    #[error("mesh has no elements")]
    Empty,
    #[error("element {element} refers to node {node}, but the mesh has {n_nodes} nodes")]
    NodeOutOfRange {
        element: usize,
        node: usize,
        n_nodes: usize,
    },
    #[error("element {element} uses node {node} twice")]
    RepeatedNode { element: usize, node: usize },
    #[error("element {element} is inverted (signed {measure_name} {measure:.3e} < 0)")]
    Inverted {
        element: usize,
        measure_name: &'static str,
        measure: f64,
    },
    #[error("element {element} is degenerate (signed {measure_name} {measure:.3e}, at most {tolerance:.3e} allowed relative to its edges)")]
    Degenerate {
        element: usize,
        measure_name: &'static str,
        measure: f64,
        tolerance: f64,
    },
    #[error("node {node} has a non-finite coordinate")]
    NonFinite { node: usize },
    #[error("node set '{name}' refers to node {node}, but the mesh has {n_nodes} nodes")]
    GroupOutOfRange {
        name: String,
        node: usize,
        n_nodes: usize,
    },
    #[error("connectivity length {len} is not a multiple of {per_element} nodes per element")]
    BadConnectivity { len: usize, per_element: usize },
    #[error("{0}")]
    Invalid(String),
}

/// A simplex mesh in `D` dimensions (`D` = 2 or 3).
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh<const D: usize> {
    /// Reference node positions (m).
    pub nodes: Vec<SVector<f64, D>>,
    /// Flat connectivity, `D + 1` node ids per element.
    pub elements: Vec<usize>,
    /// Region (layer / material) id per element; all 0 for a uniform object.
    pub regions: Vec<usize>,
    /// Named node sets (`"bottom"`, `"top"`, ...), ids sorted ascending.
    pub node_sets: BTreeMap<String, Vec<usize>>,
}

impl<const D: usize> Mesh<D> {
    /// Nodes per element: `D + 1`.
    pub const NODES_PER_ELEMENT: usize = D + 1;

    /// Builds a mesh from nodes and flat connectivity and validates it.
    pub fn new(nodes: Vec<SVector<f64, D>>, elements: Vec<usize>) -> Result<Self, MeshError> {
        let n_el = elements.len() / (D + 1);
        let mesh = Self {
            nodes,
            regions: vec![0; n_el],
            elements,
            node_sets: BTreeMap::new(),
        };
        mesh.validate()?;
        Ok(mesh)
    }

    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    pub fn n_elements(&self) -> usize {
        self.elements.len() / (D + 1)
    }

    /// Node ids of element `e`.
    pub fn element(&self, e: usize) -> &[usize] {
        &self.elements[e * (D + 1)..(e + 1) * (D + 1)]
    }

    /// Iterator over the node ids of every element.
    pub fn element_iter(&self) -> impl Iterator<Item = &[usize]> + '_ {
        self.elements.chunks_exact(D + 1)
    }

    /// Reference positions of the nodes of element `e`.
    pub fn element_positions(&self, e: usize) -> Vec<SVector<f64, D>> {
        self.element(e).iter().map(|&n| self.nodes[n]).collect()
    }

    /// Named node set, empty if absent.
    pub fn node_set(&self, name: &str) -> &[usize] {
        self.node_sets
            .get(name)
            .map(|v| v.as_slice())
            .unwrap_or(&[])
    }

    /// Stores a node set (sorted, deduplicated).
    pub fn set_node_set(&mut self, name: &str, mut ids: Vec<usize>) {
        ids.sort_unstable();
        ids.dedup();
        self.node_sets.insert(name.to_string(), ids);
    }

    /// Axis-aligned bounding box (min, max) of the reference nodes.
    pub fn bounding_box(&self) -> (SVector<f64, D>, SVector<f64, D>) {
        let mut lo = SVector::<f64, D>::repeat(f64::INFINITY);
        let mut hi = SVector::<f64, D>::repeat(f64::NEG_INFINITY);
        for p in &self.nodes {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// Sum of element areas (2D) or volumes (3D), m² or m³.
    pub fn measure(&self) -> f64 {
        (0..self.n_elements())
            .map(|e| signed_measure(&self.element_positions(e)))
            .sum()
    }

    /// Nodes whose coordinate `axis` is within `tol` of `value`.
    pub fn nodes_where(&self, axis: usize, value: f64, tol: f64) -> Vec<usize> {
        (0..self.n_nodes())
            .filter(|&i| (self.nodes[i][axis] - value).abs() <= tol)
            .collect()
    }

    /// Checks ids, orientation and non-degeneracy of every element.
    ///
    /// An element is degenerate when its signed measure is below `1e-10`
    /// times its longest edge to the power `D`.
    pub fn validate(&self) -> Result<(), MeshError> {
        let k = D + 1;
        if !self.elements.len().is_multiple_of(k) {
            return Err(MeshError::BadConnectivity {
                len: self.elements.len(),
                per_element: k,
            });
        }
        if self.elements.is_empty() {
            return Err(MeshError::Empty);
        }
        if self.regions.len() != self.n_elements() {
            return Err(MeshError::Invalid(format!(
                "{} region ids for {} elements",
                self.regions.len(),
                self.n_elements()
            )));
        }
        for (i, p) in self.nodes.iter().enumerate() {
            if p.iter().any(|c| !c.is_finite()) {
                return Err(MeshError::NonFinite { node: i });
            }
        }
        let measure_name = if D == 2 { "area" } else { "volume" };
        for e in 0..self.n_elements() {
            let ids = self.element(e);
            for (a, &n) in ids.iter().enumerate() {
                if n >= self.nodes.len() {
                    return Err(MeshError::NodeOutOfRange {
                        element: e,
                        node: n,
                        n_nodes: self.nodes.len(),
                    });
                }
                if ids[..a].contains(&n) {
                    return Err(MeshError::RepeatedNode {
                        element: e,
                        node: n,
                    });
                }
            }
            let x = self.element_positions(e);
            let m = signed_measure(&x);
            let mut longest: f64 = 0.0;
            for a in 0..k {
                for b in a + 1..k {
                    longest = longest.max((x[a] - x[b]).norm());
                }
            }
            let tolerance = 1e-10 * longest.powi(D as i32);
            if m < -tolerance {
                return Err(MeshError::Inverted {
                    element: e,
                    measure_name,
                    measure: m,
                });
            }
            if m <= tolerance {
                return Err(MeshError::Degenerate {
                    element: e,
                    measure_name,
                    measure: m,
                    tolerance,
                });
            }
        }
        for (name, ids) in &self.node_sets {
            if let Some(&n) = ids.iter().find(|&&n| n >= self.nodes.len()) {
                return Err(MeshError::GroupOutOfRange {
                    name: name.clone(),
                    node: n,
                    n_nodes: self.nodes.len(),
                });
            }
        }
        Ok(())
    }
}
