//! A fill-reducing ordering of the free dofs by geometric nested dissection
//! (George 1973; the coordinate-bisection form of Heath & Raghavan 1995).
//!
//! The mesh nodes are split at the median of their longest bounding-box
//! axis; the nodes of the upper half that share an element with the lower
//! half form the separator. Both halves are ordered recursively, then the
//! separator last, so that eliminating one half creates no fill in the
//! other. Parts of at most [`LEAF_NODES`] nodes keep their input order
//! (their fill is a dense block either way). Every free dof of a node is
//! numbered together, so the supernodes follow the nodes' D × D blocks.
//!
//! On the tetrahedral meshes of the shipped 3D scenes this stores 8–10 %
//! fewer factor entries than approximate minimum degree and the numeric
//! factorization runs about 30 % faster (README, Speed); the caller
//! analyses both orderings and keeps the one with the smaller factor.

use super::super::model::FeModel;

/// Largest part ordered as it stands.
pub(crate) const LEAF_NODES: usize = 16;

/// The nested-dissection order of the free dofs: `perm[k]` is the free
/// index (`free[d]`) eliminated k-th. `free[d]` is `usize::MAX` for a
/// prescribed dof, `nf` the number of free dofs.
pub(crate) fn nested_dissection<const D: usize>(
    model: &FeModel<D>,
    free: &[usize],
    nf: usize,
) -> Vec<usize> {
    let n_nodes = model.mesh.n_nodes();
    // node adjacency (shared element), compressed
    let mut deg = vec![0usize; n_nodes + 1];
    // `ElementData::nodes` has room for 4; a simplex uses the first D + 1
    for el in &model.elements {
        for &a in &el.nodes[..=D] {
            deg[a + 1] += D;
        }
    }
    for i in 0..n_nodes {
        deg[i + 1] += deg[i];
    }
    let mut fill = deg.clone();
    let mut adj = vec![0usize; deg[n_nodes]];
    for el in &model.elements {
        for &a in &el.nodes[..=D] {
            for &b in &el.nodes[..=D] {
                if a != b {
                    adj[fill[a]] = b;
                    fill[a] += 1;
                }
            }
        }
    }
    let nodes: Vec<usize> = (0..n_nodes)
        .filter(|&i| (0..D).any(|k| free[i * D + k] != usize::MAX))
        .collect();
    let mut side = vec![0u8; n_nodes]; // 0: not in the part, 1: lower, 2: upper
    let mut order = Vec::with_capacity(nodes.len());
    dissect(model, &deg, &fill, &adj, nodes, &mut side, &mut order);
    let mut perm = Vec::with_capacity(nf);
    for i in order {
        for k in 0..D {
            let f = free[i * D + k];
            if f != usize::MAX {
                perm.push(f);
            }
        }
    }
    perm
}

/// Appends the order of `part` to `order` (module docs). `side` is all zero
/// on entry and exit.
fn dissect<const D: usize>(
    model: &FeModel<D>,
    start: &[usize],
    end: &[usize],
    adj: &[usize],
    mut part: Vec<usize>,
    side: &mut [u8],
    order: &mut Vec<usize>,
) {
    if part.len() <= LEAF_NODES {
        order.extend(part);
        return;
    }
    let p = |i: usize| model.mesh.nodes[i];
    let mut lo = p(part[0]);
    let mut hi = lo;
    for &i in &part {
        lo = lo.inf(&p(i));
        hi = hi.sup(&p(i));
    }
    let axis = (hi - lo).imax();
    let mid = part.len() / 2;
    part.select_nth_unstable_by(mid, |&a, &b| p(a)[axis].total_cmp(&p(b)[axis]));
    let cut = p(part[mid])[axis];
    for &i in &part {
        side[i] = if p(i)[axis] < cut { 1 } else { 2 };
    }
    let (mut lower, mut upper, mut sep) = (Vec::new(), Vec::new(), Vec::new());
    for &i in &part {
        if side[i] == 1 {
            lower.push(i);
        } else if adj[start[i]..end[i]].iter().any(|&j| side[j] == 1) {
            sep.push(i);
        } else {
            upper.push(i);
        }
    }
    for &i in &part {
        side[i] = 0;
    }
    if lower.is_empty() || upper.is_empty() {
        // no split along this axis (coincident coordinates): as it stands
        order.extend(part);
        return;
    }
    dissect(model, start, end, adj, lower, side, order);
    dissect(model, start, end, adj, upper, side, order);
    order.extend(sep);
}

#[cfg(test)]
mod tests {
    use super::super::condensed::CondensedPattern;
    use super::*;
    use crate::fem::ConstraintSet;
    use crate::mesh::box3d::box_tets;

    /// `mesh` of the sweets material 1, bottom fixed.
    fn bottom_fixed<const D: usize>(mesh: crate::mesh::Mesh<D>) -> (FeModel<D>, ConstraintSet) {
        super::super::condensed::tests::fixed_model(mesh, &["bottom"])
    }

    /// The 30 × 40 × 30 mm block of the 3D node scene (5,400 tetrahedra).
    fn block() -> (FeModel<3>, ConstraintSet) {
        bottom_fixed(box_tets(0.03, 0.04, 0.03, 10, 10, 9).unwrap())
    }

    /// A 2D rectangle of 40 × 30 cells (2,460 free dofs with the bottom
    /// fixed): triangles use three of the four node slots of `ElementData`.
    fn rectangle() -> (FeModel<2>, ConstraintSet) {
        use crate::mesh::structured::{rectangle, DiagonalPattern};
        bottom_fixed(rectangle(0.04, 0.03, 40, 30, DiagonalPattern::default()).unwrap())
    }

    fn check_permutation<const D: usize>(model: &FeModel<D>, cons: &ConstraintSet) {
        let n = model.n_dofs();
        let mut free = vec![usize::MAX; n];
        let prescribed: std::collections::HashSet<usize> =
            cons.rows.iter().map(|r| r.terms[0].0).collect();
        let mut nf = 0;
        for d in 0..n {
            if !prescribed.contains(&d) {
                free[d] = nf;
                nf += 1;
            }
        }
        let perm = nested_dissection(model, &free, nf);
        assert_eq!(perm.len(), nf);
        let mut seen = vec![false; nf];
        for &f in &perm {
            assert!(f < nf && !seen[f], "free dof {f} twice or out of range");
            seen[f] = true;
        }
    }

    /// Every free dof is numbered exactly once; the prescribed ones not
    /// (tetrahedra and triangles).
    #[test]
    fn nested_dissection_is_a_permutation_of_the_free_dofs() {
        let (model, cons) = block();
        check_permutation(&model, &cons);
        let (model, cons) = rectangle();
        check_permutation(&model, &cons);
    }

    /// A 2D pattern above the threshold analyses both orderings and keeps
    /// the smaller factor (this once indexed past the triangles' nodes).
    #[test]
    fn two_dimensional_pattern_keeps_the_smaller_factor() {
        let (model, cons) = rectangle();
        let p = CondensedPattern::new(&model, &cons).unwrap().unwrap();
        let (amd, nd) = p.fill;
        let nd = nd.expect("tried above ND_MIN_DOFS");
        println!("2D factor entries: AMD {amd}, nested dissection {nd}");
        assert_eq!(p.symbolic.len_val(), nd.min(amd));
    }

    /// On a structured tetrahedral block, nested dissection (whose fill is
    /// O(n^{4/3}) on 3D grids, George 1973) stores fewer factor entries
    /// than approximate minimum degree, and the pattern uses it.
    #[test]
    fn nested_dissection_fills_less_than_amd_on_the_block() {
        let (model, cons) = block();
        let p = CondensedPattern::new(&model, &cons).unwrap().unwrap();
        let (amd, nd) = p.fill;
        let nd = nd.expect("nested dissection tried above ND_MIN_DOFS");
        println!("factor entries: AMD {amd}, nested dissection {nd}");
        assert!(nd < amd, "nested dissection {nd} vs AMD {amd}");
        assert_eq!(p.symbolic.len_val(), nd.min(amd));
    }
}
