//! Layered objects (thesis 4.1): a rectangle made of horizontal layers of
//! different five-element materials, in two formulations.
//!
//! * [`LayerMode::Separate`] (the thesis's): every layer is its own uniform
//!   structured mesh (disjoint node ranges, region = layer index); the nodes
//!   of a shared boundary are coupled by the displacement constraint
//!   u^bott = u^top (Eq. 4.1), one row u_a − u_b = 0 per component and pair.
//!   Its multiplier ℓ acts as +ℓ on the lower node and −ℓ on the upper one,
//!   so F^top = −F^bott (4.1). The implicit solver enforces the rows exactly
//!   (the limit ω → ∞ of the stabilization Eq. 4.2).
//! * [`LayerMode::Conforming`]: the same meshes with the coincident interface
//!   nodes merged, i.e. one mesh with per-element materials.
//!
//! Since the constraint u_a = u_b is exactly a node merge, the two
//! formulations give the same discrete solution up to solver rounding.

use crate::material::FiveElement;
use crate::mesh::structured::{rectangle, DiagonalPattern};
use crate::mesh::{Mesh, MeshError};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Which formulation a layered object uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LayerMode {
    /// Separate meshes coupled by interface constraints (4.1, default).
    #[default]
    Separate,
    /// One conforming mesh with per-element materials.
    Conforming,
}

/// One resolved layer, bottom to top.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    pub name: String,
    /// Bottom coordinate y0 (m) and height (m, > 0).
    pub y0: f64,
    pub height: f64,
    /// Element rows of the layer, ≥ 1.
    pub rows: usize,
    pub material: FiveElement,
    /// Density (kg/m³), > 0.
    pub density: f64,
    /// Name of the material preset ("inline" otherwise).
    pub material_name: String,
}

/// Errors in a layer stack.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayerError {
    #[error("layer {index} ('{name}'): {message}")]
    Layer {
        index: usize,
        name: String,
        message: String,
    },
    #[error("layered object: {0}")]
    Mesh(#[from] MeshError),
}

/// A layered object ready for [`crate::fem::FeModel::new`].
#[derive(Debug, Clone)]
pub struct LayeredObject {
    pub mesh: Mesh<2>,
    pub materials: Vec<FiveElement>,
    pub densities: Vec<f64>,
    /// (lower-layer node, upper-layer node) pairs to constrain (Separate
    /// only; empty for Conforming).
    pub interface_pairs: Vec<(usize, usize)>,
    pub mode: LayerMode,
}

/// Checks that layers stack without gaps or overlaps, bottom to top,
/// starting at y = 0: layer k must start where layer k−1 ends (within
/// 1e-9 of the total height).
pub fn check_stack(layers: &[Layer]) -> Result<(), LayerError> {
    let total: f64 = layers.iter().map(|l| l.height).sum();
    let tol = 1e-9 * total.max(1e-12);
    let mut top = 0.0;
    for (index, l) in layers.iter().enumerate() {
        let e = |message: String| LayerError::Layer {
            index,
            name: l.name.clone(),
            message,
        };
        if !(l.height > 0.0 && l.height.is_finite()) {
            return Err(e(format!("height must be > 0 m, got {}", l.height)));
        }
        if l.rows == 0 {
            return Err(e("rows must be >= 1".into()));
        }
        if !(l.density > 0.0 && l.density.is_finite()) {
            return Err(e(format!("density must be > 0 kg/m^3, got {}", l.density)));
        }
        if l.y0 < top - tol {
            return Err(e(format!(
                "overlaps the layer below: starts at y = {} m but the layers below reach y = {top} m",
                l.y0
            )));
        }
        if l.y0 > top + tol {
            return Err(e(format!(
                "leaves a gap: starts at y = {} m but the layers below end at y = {top} m",
                l.y0
            )));
        }
        top = l.y0 + l.height;
    }
    if layers.is_empty() {
        return Err(LayerError::Layer {
            index: 0,
            name: String::new(),
            message: "a layered object needs at least one layer".into(),
        });
    }
    Ok(())
}

/// Builds a `width × Σ height` layered rectangle, `nx` columns, each layer
/// `rows` rows. Node sets: `bottom` (y = 0), `top` (y = H), `left`, `right`,
/// and `interface<k>` (nodes on the top of layer k; for Separate the lower
/// layer's copies).
pub fn layered_rectangle(
    width: f64,
    nx: usize,
    layers: &[Layer],
    pattern: DiagonalPattern,
    mode: LayerMode,
) -> Result<LayeredObject, LayerError> {
    check_stack(layers)?;
    let mut nodes: Vec<Vector2<f64>> = Vec::new();
    let mut elements = Vec::new();
    let mut regions = Vec::new();
    let mut pairs = Vec::new();
    let mut prev_top: Vec<usize> = Vec::new();
    let mut bottom = Vec::new();
    let mut left = Vec::new();
    let mut right = Vec::new();
    let mut interfaces = Vec::new();
    for (k, l) in layers.iter().enumerate() {
        let m = rectangle(width, l.height, nx, l.rows, pattern)?;
        let off = nodes.len();
        nodes.extend(m.nodes.iter().map(|p| Vector2::new(p.x, p.y + l.y0)));
        elements.extend(m.elements.iter().map(|&i| i + off));
        regions.extend(std::iter::repeat_n(k, m.n_elements()));
        let b: Vec<usize> = m.node_set("bottom").iter().map(|&i| i + off).collect();
        if k == 0 {
            bottom = b.clone();
        } else {
            // node sets are sorted by id = column order
            pairs.extend(prev_top.iter().copied().zip(b.iter().copied()));
            interfaces.push(prev_top.clone());
        }
        left.extend(m.node_set("left").iter().map(|&i| i + off));
        right.extend(m.node_set("right").iter().map(|&i| i + off));
        prev_top = m.node_set("top").iter().map(|&i| i + off).collect();
    }
    let top = prev_top;
    let mut mesh = Mesh {
        nodes,
        elements,
        regions,
        node_sets: Default::default(),
    };
    let mut sets = vec![
        ("bottom".to_string(), bottom),
        ("top".to_string(), top),
        ("left".to_string(), left),
        ("right".to_string(), right),
    ];
    for (k, s) in interfaces.into_iter().enumerate() {
        sets.push((format!("interface{k}"), s));
    }
    let materials = layers.iter().map(|l| l.material).collect();
    let densities = layers.iter().map(|l| l.density).collect();
    if mode == LayerMode::Conforming {
        // merge upper copies into lower nodes, renumber compactly
        let n = mesh.nodes.len();
        let mut target: Vec<usize> = (0..n).collect();
        for &(a, b) in &pairs {
            target[b] = a;
        }
        let mut new_id = vec![usize::MAX; n];
        let mut kept = Vec::new();
        for i in 0..n {
            if target[i] == i {
                new_id[i] = kept.len();
                kept.push(mesh.nodes[i]);
            }
        }
        let map = |i: usize| new_id[target[i]];
        mesh.nodes = kept;
        mesh.elements = mesh.elements.iter().map(|&i| map(i)).collect();
        for (_, s) in sets.iter_mut() {
            *s = s.iter().map(|&i| map(i)).collect();
        }
        pairs.clear();
    }
    for (name, s) in sets {
        mesh.set_node_set(&name, s);
    }
    mesh.validate()?;
    Ok(LayeredObject {
        mesh,
        materials,
        densities,
        interface_pairs: pairs,
        mode,
    })
}

/// Adds the interface rows u_a − u_b = 0 (both components) to `cons` in
/// group "interface".
pub fn add_interface_rows(cons: &mut crate::fem::ConstraintSet, pairs: &[(usize, usize)]) {
    if pairs.is_empty() {
        return;
    }
    let g = cons.group("interface");
    for &(a, b) in pairs {
        for k in 0..2 {
            cons.push(
                vec![(a * 2 + k, 1.0), (b * 2 + k, -1.0)],
                crate::fem::Trajectory::constant(0.0),
                g,
            );
        }
    }
}
