//! Tests of the 3D box mesh, the Gmsh MSH 4.1 reader and the VTK writer.
//!
//! The Gmsh tests run the `gmsh` program (Debian package `gmsh`) on the
//! `.geo` files in `tests/data/`; they fail, not skip, when it is missing.

use nalgebra::{Vector2, Vector3};
use rheograsp::mesh::box3d::box_tets;
use rheograsp::mesh::gmsh::{load_msh2, load_msh3, parse_msh3, MeshFileError};
use rheograsp::mesh::structured::{rectangle, DiagonalPattern};
use rheograsp::mesh::{signed_measure, Mesh};
use rheograsp::output::vtk::{write_pvd, write_vtu, Field, VtkError, VTK_TETRA, VTK_TRIANGLE};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

fn rel_close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(a.abs())
}

/// Boundary faces (faces of exactly one tetrahedron) as node triples, after
/// checking that no face belongs to more than two tetrahedra and that the
/// two tetrahedra of an interior face lie on opposite sides of it.
fn boundary_faces(mesh: &Mesh<3>) -> Vec<[usize; 3]> {
    // face (sorted) -> list of (element, opposite vertex)
    let mut faces: HashMap<[usize; 3], Vec<(usize, usize)>> = HashMap::new();
    for (e, tet) in mesh.element_iter().enumerate() {
        for skip in 0..4 {
            let mut f = [0usize; 3];
            let mut k = 0;
            for (a, &n) in tet.iter().enumerate() {
                if a != skip {
                    f[k] = n;
                    k += 1;
                }
            }
            f.sort_unstable();
            faces.entry(f).or_default().push((e, tet[skip]));
        }
    }
    let mut boundary = Vec::new();
    for (f, owners) in &faces {
        match owners.len() {
            1 => boundary.push(*f),
            2 => {
                // Opposite vertices on opposite sides of the face plane.
                let p = |n: usize| mesh.nodes[n];
                let s0 = signed_measure(&[p(f[0]), p(f[1]), p(f[2]), p(owners[0].1)]);
                let s1 = signed_measure(&[p(f[0]), p(f[1]), p(f[2]), p(owners[1].1)]);
                assert!(
                    s0 * s1 < 0.0,
                    "interior face {f:?} has both tetrahedra {owners:?} on one side"
                );
            }
            n => panic!("face {f:?} belongs to {n} tetrahedra (at most 2 allowed)"),
        }
    }
    boundary
}

fn tri_area(mesh: &Mesh<3>, f: &[usize; 3]) -> f64 {
    let (a, b, c) = (mesh.nodes[f[0]], mesh.nodes[f[1]], mesh.nodes[f[2]]);
    0.5 * (b - a).cross(&(c - a)).norm()
}

/// Checks boundary faces lie on the faces of the box [0,W]x[0,T]x[0,H] and
/// that their total area is the box surface area.
fn check_box_boundary(mesh: &Mesh<3>, size: [f64; 3], tol: f64) {
    let faces = boundary_faces(mesh);
    let mut area = 0.0;
    for f in &faces {
        let on_plane = (0..3).any(|axis| {
            [0.0, size[axis]].iter().any(|&v| {
                f.iter()
                    .all(|&n| (mesh.nodes[n][axis] - v).abs() <= tol * size[axis])
            })
        });
        assert!(on_plane, "boundary face {f:?} is not on a face of the box");
        area += tri_area(mesh, f);
    }
    let [w, t, h] = size;
    let expected = 2.0 * (w * t + w * h + t * h);
    assert!(
        rel_close(area, expected, 1e-12),
        "boundary area {area} != box surface {expected}"
    );
}

// ---------------------------------------------------------------------------
// box_tets
// ---------------------------------------------------------------------------

#[test]
fn box_volume_counts_orientation() {
    for &(w, t, h, nx, ny, nz) in &[
        (0.04, 0.03, 0.02, 3usize, 2usize, 4usize),
        (1.0, 1.0, 1.0, 1, 1, 1),
        (0.07, 0.011, 0.013, 5, 1, 3),
    ] {
        let mesh = box_tets(w, t, h, nx, ny, nz).unwrap();
        assert_eq!(mesh.n_nodes(), (nx + 1) * (ny + 1) * (nz + 1));
        assert_eq!(mesh.n_elements(), 6 * nx * ny * nz);
        let cell_tet = (w / nx as f64) * (t / ny as f64) * (h / nz as f64) / 6.0;
        let mut vol = 0.0;
        for e in 0..mesh.n_elements() {
            let v = signed_measure(&mesh.element_positions(e));
            assert!(v > 0.0, "tet {e} has volume {v}");
            assert!(rel_close(v, cell_tet, 1e-10), "tet {e}: {v} vs {cell_tet}");
            vol += v;
        }
        assert!(
            rel_close(vol, w * t * h, 1e-12),
            "volume {vol} vs {}",
            w * t * h
        );
        assert!(rel_close(mesh.measure(), w * t * h, 1e-12));
        let (lo, hi) = mesh.bounding_box();
        assert_eq!(lo, Vector3::zeros());
        assert_eq!(hi, Vector3::new(w, t, h));
    }
}

#[test]
fn box_is_conforming() {
    let (w, t, h) = (0.04, 0.03, 0.02);
    let (nx, ny, nz) = (3, 2, 4);
    let mesh = box_tets(w, t, h, nx, ny, nz).unwrap();
    let faces = boundary_faces(&mesh);
    // Each boundary square is cut into 2 triangles.
    assert_eq!(faces.len(), 4 * (nx * ny + nx * nz + ny * nz));
    check_box_boundary(&mesh, [w, t, h], 1e-14);
    // Euler characteristic of a ball: V - E + F - C = 1.
    let mut edges = std::collections::HashSet::new();
    let mut tris = std::collections::HashSet::new();
    for tet in mesh.element_iter() {
        for a in 0..4 {
            for b in a + 1..4 {
                edges.insert((tet[a].min(tet[b]), tet[a].max(tet[b])));
                for c in b + 1..4 {
                    let mut f = [tet[a], tet[b], tet[c]];
                    f.sort_unstable();
                    tris.insert(f);
                }
            }
        }
    }
    let chi =
        mesh.n_nodes() as i64 - edges.len() as i64 + tris.len() as i64 - mesh.n_elements() as i64;
    assert_eq!(chi, 1);
}

#[test]
fn box_node_sets_and_ids() {
    let (w, t, h) = (0.05, 0.02, 0.03);
    let (nx, ny, nz) = (4, 2, 3);
    let mesh = box_tets(w, t, h, nx, ny, nz).unwrap();
    let tol = 1e-12;
    let expect = [
        ("bottom", 2, 0.0, (nx + 1) * (ny + 1)),
        ("top", 2, h, (nx + 1) * (ny + 1)),
        ("front", 1, 0.0, (nx + 1) * (nz + 1)),
        ("back", 1, t, (nx + 1) * (nz + 1)),
        ("left", 0, 0.0, (ny + 1) * (nz + 1)),
        ("right", 0, w, (ny + 1) * (nz + 1)),
    ];
    for (name, axis, value, count) in expect {
        let set = mesh.node_set(name);
        assert_eq!(set.len(), count, "node set {name}");
        assert_eq!(
            set,
            mesh.nodes_where(axis, value, tol).as_slice(),
            "node set {name}"
        );
    }
    // Documented id scheme.
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let p = mesh.nodes[i + (nx + 1) * (j + (ny + 1) * k)];
                let q = Vector3::new(
                    w * i as f64 / nx as f64,
                    t * j as f64 / ny as f64,
                    h * k as f64 / nz as f64,
                );
                assert!((p - q).norm() < 1e-15, "node ({i},{j},{k}) at {p:?}");
            }
        }
    }
}

#[test]
fn box_rejects_bad_input() {
    assert!(box_tets(0.0, 1.0, 1.0, 1, 1, 1).is_err());
    assert!(box_tets(1.0, -1.0, 1.0, 1, 1, 1).is_err());
    assert!(box_tets(1.0, 1.0, f64::NAN, 1, 1, 1).is_err());
    assert!(box_tets(1.0, 1.0, f64::INFINITY, 1, 1, 1).is_err());
    assert!(box_tets(1.0, 1.0, 1.0, 0, 1, 1).is_err());
    assert!(box_tets(1.0, 1.0, 1.0, usize::MAX, usize::MAX, 2).is_err());
    assert!(box_tets(1.0, 1.0, 1.0, usize::MAX, 1, 1).is_err());
    assert!(box_tets(1.0, 1.0, 1.0, 1000, 1000, 1000).is_err());
}

// ---------------------------------------------------------------------------
// Gmsh: files made by the gmsh program
// ---------------------------------------------------------------------------

const BOX: [f64; 3] = [0.04, 0.03, 0.02]; // tests/data/box_layers.geo
const RECT: [f64; 2] = [0.05, 0.03]; // tests/data/rect2d.geo

fn data_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Runs `gmsh -<dim> <geo> -format msh41 [-bin] -o <out>`.
fn run_gmsh(geo: &str, dim: u32, binary: bool, out: &Path) {
    let mut cmd = Command::new("gmsh");
    cmd.arg(format!("-{dim}"))
        .arg(data_file(geo))
        .args(["-format", "msh41"]);
    if binary {
        cmd.arg("-bin");
    }
    cmd.arg("-o").arg(out);
    let output = match cmd.output() {
        Ok(o) => o,
        Err(e) => panic!(
            "cannot run `gmsh` ({e}): these tests need the Gmsh mesher on PATH; \
             install it with `apt-get install gmsh` (CI installs it)"
        ),
    };
    assert!(
        output.status.success() && out.exists(),
        "gmsh failed on {geo}: {}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout)
    );
}

/// ASCII and binary MSH 4.1 files of `geo` in `dir`.
fn gmsh_pair(geo: &str, dim: u32, dir: &Path) -> (PathBuf, PathBuf) {
    let ascii = dir.join("ascii.msh");
    let binary = dir.join("binary.msh");
    run_gmsh(geo, dim, false, &ascii);
    run_gmsh(geo, dim, true, &binary);
    let head = |p: &Path| {
        let b = std::fs::read(p).unwrap();
        String::from_utf8_lossy(&b[..20]).into_owned()
    };
    assert!(head(&ascii).starts_with("$MeshFormat\n4.1 0 8\n"));
    assert!(head(&binary).starts_with("$MeshFormat\n4.1 1 8\n"));
    (ascii, binary)
}

fn assert_same_mesh<const D: usize>(a: &Mesh<D>, b: &Mesh<D>) {
    assert_eq!(a.n_nodes(), b.n_nodes());
    assert_eq!(a.elements, b.elements);
    assert_eq!(a.regions, b.regions);
    assert_eq!(a.node_sets, b.node_sets);
    for (p, q) in a.nodes.iter().zip(&b.nodes) {
        // Gmsh prints ASCII coordinates with 16 significant digits.
        assert!((p - q).norm() <= 1e-15 * (1.0 + p.norm()), "{p:?} vs {q:?}");
    }
}

#[test]
fn gmsh_box_ascii_and_binary() {
    let dir = tempfile::tempdir().unwrap();
    let (ascii, binary) = gmsh_pair("box_layers.geo", 3, dir.path());
    let (mesh, names) = load_msh3(&ascii).unwrap();
    let (mesh_b, names_b) = load_msh3(&binary).unwrap();
    assert_same_mesh(&mesh, &mesh_b);
    assert_eq!(names, names_b);

    let [w, t, h] = BOX;
    assert!(mesh.n_elements() > 50, "{} tets", mesh.n_elements());
    for e in 0..mesh.n_elements() {
        assert!(signed_measure(&mesh.element_positions(e)) > 0.0, "tet {e}");
    }
    assert!(
        rel_close(mesh.measure(), w * t * h, 1e-12),
        "{}",
        mesh.measure()
    );
    check_box_boundary(&mesh, BOX, 1e-12);

    // Node sets against the coordinates.
    let tol = 1e-12;
    let bottom = mesh.node_set("bottom");
    assert!(bottom.len() >= 4);
    assert!(bottom.iter().all(|&n| mesh.nodes[n].z.abs() <= tol));
    assert_eq!(bottom, mesh.nodes_where(2, 0.0, tol).as_slice());
    assert_eq!(mesh.node_set("top"), mesh.nodes_where(2, h, tol).as_slice());
    let corner = mesh.node_set("corner");
    assert_eq!(corner.len(), 1);
    assert!(mesh.nodes[corner[0]].norm() <= tol);
    let edge: Vec<usize> = (0..mesh.n_nodes())
        .filter(|&n| mesh.nodes[n].y.abs() <= tol && mesh.nodes[n].z.abs() <= tol)
        .collect();
    assert!(edge.len() >= 2);
    assert_eq!(mesh.node_set("front_bottom_edge"), edge.as_slice());
    assert_eq!(mesh.node_sets.len(), 6, "{:?}", mesh.node_sets.keys());
    // Volumes are physical groups too: "lower" holds the nodes with z <= H/2.
    let lower: Vec<usize> = (0..mesh.n_nodes())
        .filter(|&n| mesh.nodes[n].z <= h / 2.0 + tol)
        .collect();
    assert_eq!(mesh.node_set("lower"), lower.as_slice());

    // Regions: two layers of half the volume each.
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(sorted, ["lower", "upper"]);
    assert_eq!(
        mesh.regions[0], 0,
        "region ids in order of first appearance"
    );
    let mut vol = [0.0; 2];
    for e in 0..mesh.n_elements() {
        let x = mesh.element_positions(e);
        let zc = x.iter().map(|p| p.z).sum::<f64>() / 4.0;
        let r = mesh.regions[e];
        let expected = if zc < h / 2.0 { "lower" } else { "upper" };
        assert_eq!(names[r], expected, "tet {e} centroid z {zc}");
        vol[r] += signed_measure(&x);
    }
    for v in vol {
        assert!(rel_close(v, w * t * h / 2.0, 1e-12), "{v}");
    }

    // The 3D file is not a planar triangle mesh.
    let err = load_msh2(&ascii).unwrap_err().to_string();
    assert!(
        err.contains("ascii.msh") && err.contains("tetrahedra"),
        "{err}"
    );
}

#[test]
fn gmsh_rectangle_2d() {
    let dir = tempfile::tempdir().unwrap();
    let (ascii, binary) = gmsh_pair("rect2d.geo", 2, dir.path());
    let (mesh, names) = load_msh2(&ascii).unwrap();
    let (mesh_b, names_b) = load_msh2(&binary).unwrap();
    assert_same_mesh(&mesh, &mesh_b);
    assert_eq!(names, names_b);
    assert_eq!(names, ["object"]);
    assert!(mesh.regions.iter().all(|&r| r == 0));
    let [w, h] = RECT;
    assert!(mesh.n_elements() > 10);
    for e in 0..mesh.n_elements() {
        assert!(signed_measure(&mesh.element_positions(e)) > 0.0);
    }
    assert!(rel_close(mesh.measure(), w * h, 1e-12));
    let tol = 1e-12;
    assert_eq!(
        mesh.node_set("bottom"),
        mesh.nodes_where(1, 0.0, tol).as_slice()
    );
    assert_eq!(mesh.node_set("top"), mesh.nodes_where(1, h, tol).as_slice());
    assert_eq!(mesh.node_set("object").len(), mesh.n_nodes());
    assert!(mesh.node_set("bottom").len() >= 5);
    // A 2D file has no tetrahedra.
    let err = load_msh3(&binary).unwrap_err().to_string();
    assert!(
        err.contains("binary.msh") && err.contains("tetrahedra"),
        "{err}"
    );
}

/// Node tag -> position and the tetrahedra (node tags, file order) with
/// their volume entity's first physical tag, read by the independent
/// `mshio` parser. Its node blocks keep their tags only when the file's
/// tags are sparse; dense files (Gmsh's default) number the nodes
/// `min_tag..` in file order.
#[allow(clippy::type_complexity)]
fn mshio_read(path: &Path) -> (HashMap<u64, [f64; 3]>, Vec<([u64; 4], Option<i32>)>) {
    let data = std::fs::read(path).unwrap();
    let msh = mshio::parse_msh_bytes(&data).unwrap_or_else(|e| panic!("mshio: {e:?}"));
    let nodes = msh.data.nodes.expect("mshio: no $Nodes");
    let mut tags = HashMap::new();
    let mut next = nodes.min_node_tag;
    for b in &nodes.node_blocks {
        let mut in_block: Vec<(usize, u64)> = match &b.node_tags {
            Some(map) => map.iter().map(|(&t, &i)| (i, t)).collect(),
            None => (0..b.nodes.len()).map(|i| (i, next + i as u64)).collect(),
        };
        in_block.sort_unstable();
        for (i, t) in in_block {
            let n = &b.nodes[i];
            assert!(
                tags.insert(t, [n.x, n.y, n.z]).is_none(),
                "node tag {t} twice"
            );
        }
        next += b.nodes.len() as u64;
    }
    let volumes: HashMap<i32, Option<i32>> = msh
        .data
        .entities
        .expect("mshio: no $Entities")
        .volumes
        .iter()
        .map(|v| (v.tag, v.physical_tags.first().copied()))
        .collect();
    let mut tets = Vec::new();
    for b in &msh
        .data
        .elements
        .expect("mshio: no $Elements")
        .element_blocks
    {
        if b.element_type == mshio::ElementType::Tet4 {
            let phys = volumes.get(&b.entity_tag).copied().flatten();
            for e in &b.elements {
                tets.push(([e.nodes[0], e.nodes[1], e.nodes[2], e.nodes[3]], phys));
            }
        }
    }
    (tags, tets)
}

/// The reader agrees with `mshio`, an independent MSH 4.1 parser, on real
/// Gmsh files (ASCII and binary): the same tetrahedra in file order, with
/// the same corner positions (as a set: the reader may flip an element),
/// and the same region partition (same physical tag = same region).
#[test]
fn gmsh_reader_agrees_with_mshio() {
    let dir = tempfile::tempdir().unwrap();
    let (ascii, binary) = gmsh_pair("box_layers.geo", 3, dir.path());
    for path in [&ascii, &binary] {
        let (mesh, _) = load_msh3(path).unwrap();
        let (pos, tets) = mshio_read(path);
        assert_eq!(tets.len(), mesh.n_elements(), "{}", path.display());
        let key = |p: [f64; 3]| p.map(f64::to_bits);
        let mut region_of_phys: HashMap<Option<i32>, usize> = HashMap::new();
        for (e, (tags, phys)) in tets.iter().enumerate() {
            let mut theirs: Vec<[u64; 3]> = tags.iter().map(|t| key(pos[t])).collect();
            let mut ours: Vec<[u64; 3]> = mesh
                .element_positions(e)
                .iter()
                .map(|p| key([p.x, p.y, p.z]))
                .collect();
            theirs.sort_unstable();
            ours.sort_unstable();
            assert_eq!(ours, theirs, "tet {e} of {}", path.display());
            let r = *region_of_phys.entry(*phys).or_insert(mesh.regions[e]);
            assert_eq!(r, mesh.regions[e], "tet {e}: region");
        }
        assert_eq!(region_of_phys.len(), 2, "two layers");
        // Every mesh node is a node of the file, each used once.
        let mut file_nodes: Vec<[u64; 3]> = tets
            .iter()
            .flat_map(|(t, _)| t.iter().map(|t| key(pos[t])))
            .collect();
        file_nodes.sort_unstable();
        file_nodes.dedup();
        let mut mesh_nodes: Vec<[u64; 3]> =
            mesh.nodes.iter().map(|p| key([p.x, p.y, p.z])).collect();
        mesh_nodes.sort_unstable();
        assert_eq!(mesh_nodes, file_nodes);
    }
}

// ---------------------------------------------------------------------------
// Gmsh: hand-made files (spec layout, sparse tags, flipped element)
// ---------------------------------------------------------------------------

/// One tetrahedron (0, e2, e1, e3) — negatively oriented — with sparse node
/// tags 10..40 in two node blocks, a triangle on z = 0 in surface 1
/// (physical "bottom") and the tet in volume 1 (physical "object").
const SMALL_ASCII: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
2
2 1 \"bottom\"
3 2 \"object\"
$EndPhysicalNames
$Entities
0 0 1 1
1 0 0 0 1 1 0 1 1 0
1 0 0 0 1 1 1 1 2 1 1
$EndEntities
$Nodes
2 4 10 40
2 1 0 3
10
20
30
0 0 0
1 0 0
0 1 0
3 1 0 1
40
0 0 1
$EndNodes
$Elements
2 2 1 2
2 1 2 1
1 10 30 20
3 1 4 1
2 10 30 20 40
$EndElements
";

/// The same content as [`SMALL_ASCII`] in binary, built from the MSH 4.1
/// specification with the given endianness and size of `size_t`.
fn small_binary(big_endian: bool, size_t: usize) -> Vec<u8> {
    let mut b: Vec<u8> = Vec::new();
    let int = |b: &mut Vec<u8>, v: i32| {
        if big_endian {
            b.extend_from_slice(&v.to_be_bytes())
        } else {
            b.extend_from_slice(&v.to_le_bytes())
        }
    };
    let size = |b: &mut Vec<u8>, v: u64| {
        let bytes = if big_endian {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        if size_t == 8 {
            b.extend_from_slice(&bytes)
        } else if big_endian {
            b.extend_from_slice(&bytes[4..])
        } else {
            b.extend_from_slice(&bytes[..4])
        }
    };
    let dbl = |b: &mut Vec<u8>, v: f64| {
        if big_endian {
            b.extend_from_slice(&v.to_be_bytes())
        } else {
            b.extend_from_slice(&v.to_le_bytes())
        }
    };
    b.extend_from_slice(format!("$MeshFormat\n4.1 1 {size_t}\n").as_bytes());
    int(&mut b, 1);
    b.extend_from_slice(b"\n$EndMeshFormat\n");
    b.extend_from_slice(b"$PhysicalNames\n2\n2 1 \"bottom\"\n3 2 \"object\"\n$EndPhysicalNames\n");
    b.extend_from_slice(b"$Entities\n");
    for n in [0, 0, 1, 1] {
        size(&mut b, n);
    }
    // surface 1
    int(&mut b, 1);
    for v in [0.0, 0.0, 0.0, 1.0, 1.0, 0.0] {
        dbl(&mut b, v);
    }
    size(&mut b, 1);
    int(&mut b, 1);
    size(&mut b, 0);
    // volume 1
    int(&mut b, 1);
    for v in [0.0, 0.0, 0.0, 1.0, 1.0, 1.0] {
        dbl(&mut b, v);
    }
    size(&mut b, 1);
    int(&mut b, 2);
    size(&mut b, 1);
    int(&mut b, 1);
    b.extend_from_slice(b"\n$EndEntities\n$Nodes\n");
    for n in [2, 4, 10, 40] {
        size(&mut b, n);
    }
    int(&mut b, 2);
    int(&mut b, 1);
    int(&mut b, 0);
    size(&mut b, 3);
    for t in [10, 20, 30] {
        size(&mut b, t);
    }
    for v in [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        dbl(&mut b, v);
    }
    int(&mut b, 3);
    int(&mut b, 1);
    int(&mut b, 0);
    size(&mut b, 1);
    size(&mut b, 40);
    for v in [0.0, 0.0, 1.0] {
        dbl(&mut b, v);
    }
    b.extend_from_slice(b"\n$EndNodes\n$Elements\n");
    for n in [2, 2, 1, 2] {
        size(&mut b, n);
    }
    int(&mut b, 2);
    int(&mut b, 1);
    int(&mut b, 2);
    size(&mut b, 1);
    for t in [1, 10, 30, 20] {
        size(&mut b, t);
    }
    int(&mut b, 3);
    int(&mut b, 1);
    int(&mut b, 4);
    size(&mut b, 1);
    for t in [2, 10, 30, 20, 40] {
        size(&mut b, t);
    }
    b.extend_from_slice(b"\n$EndElements\n");
    b
}

#[test]
fn small_file_flip_sparse_tags_and_binary_variants() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("small.msh");
    std::fs::write(&p, SMALL_ASCII).unwrap();
    let (mesh, names) = load_msh3(&p).unwrap();
    assert_eq!(names, ["object"]);
    assert_eq!(mesh.n_nodes(), 4);
    assert_eq!(mesh.nodes[3], Vector3::new(0.0, 0.0, 1.0));
    assert_eq!(mesh.n_elements(), 1);
    // The file's tet (0, e2, e1, e3) has volume -1/6: flipped to +1/6.
    let v = signed_measure(&mesh.element_positions(0));
    assert!((v - 1.0 / 6.0).abs() < 1e-15, "{v}");
    let mut ids = mesh.element(0).to_vec();
    ids.sort_unstable();
    assert_eq!(ids, [0, 1, 2, 3]);
    assert_eq!(mesh.node_set("bottom"), [0, 1, 2]);
    assert_eq!(mesh.node_set("object"), [0, 1, 2, 3]);

    for (big, st) in [(false, 8), (true, 8), (false, 4), (true, 4)] {
        let q = dir.path().join(format!("small_{big}_{st}.msh"));
        std::fs::write(&q, small_binary(big, st)).unwrap();
        let (m, n) = load_msh3(&q).unwrap_or_else(|e| panic!("big endian {big}, size_t {st}: {e}"));
        assert_eq!(m, mesh, "big endian {big}, size_t {st}");
        assert_eq!(n, names);
    }
}

#[test]
fn non_planar_2d_is_rejected() {
    // Three triangles' nodes with z not constant.
    let text = SMALL_ASCII.replace("0 1 0\n3 1 0 1", "0 1 0.5\n3 1 0 1");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tilted.msh");
    // Keep only the triangle: drop the tet block.
    let text = text
        .replace("2 2 1 2\n", "1 1 1 1\n")
        .replace("3 1 4 1\n2 10 30 20 40\n", "");
    std::fs::write(&p, text).unwrap();
    let err = load_msh2(&p).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("tilted.msh") && msg.contains("constant z"),
        "{msg}"
    );
}

// ---------------------------------------------------------------------------
// Gmsh: corrupted files
// ---------------------------------------------------------------------------

fn load_err(path: &Path) -> String {
    match load_msh3(path) {
        Ok((m, _)) => panic!(
            "{} loaded ({} tets) but is corrupt",
            path.display(),
            m.n_elements()
        ),
        Err(e) => e.to_string(),
    }
}

/// Cut points: every `step` bytes plus the bytes around each `$` marker.
fn cut_points(data: &[u8], step: usize) -> Vec<usize> {
    let mut cuts: Vec<usize> = (0..data.len() - 1).step_by(step).collect();
    for (i, &b) in data.iter().enumerate() {
        if b == b'$' {
            cuts.extend([i.saturating_sub(1), i, i + 1, i + 4]);
        }
    }
    cuts.retain(|&c| c + 1 < data.len());
    cuts.sort_unstable();
    cuts.dedup();
    cuts
}

#[test]
fn truncated_files_give_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let (ascii, binary) = gmsh_pair("box_layers.geo", 3, dir.path());
    for (src, marker) in [(&ascii, "line "), (&binary, "byte offset ")] {
        let data = std::fs::read(src).unwrap();
        let cut_path = dir.path().join("cut.msh");
        for cut in cut_points(&data, data.len() / 150) {
            std::fs::write(&cut_path, &data[..cut]).unwrap();
            let msg = load_err(&cut_path);
            assert!(msg.contains("cut.msh"), "cut at {cut}: {msg}");
            // A file cut before its first section has no section to report.
            if cut > 20 {
                assert!(
                    msg.contains(marker) || msg.contains("expected a $"),
                    "cut at {cut}: {msg}"
                );
            }
        }
    }
    // Same for the hand-made files, at every byte.
    let small_dir = tempfile::tempdir().unwrap();
    for (data, marker) in [
        (SMALL_ASCII.as_bytes().to_vec(), "line "),
        (small_binary(true, 4), "byte offset "),
    ] {
        let p = small_dir.path().join("small_cut.msh");
        for cut in 0..data.len() - 1 {
            std::fs::write(&p, &data[..cut]).unwrap();
            let msg = load_err(&p);
            assert!(msg.contains("small_cut.msh"), "{msg}");
            if cut > 20 {
                assert!(
                    msg.contains(marker) || msg.contains("expected a $"),
                    "cut at {cut}: {msg}"
                );
            }
        }
    }
}

#[test]
fn garbled_ascii_names_file_section_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("garbled.msh");
    let lines: Vec<&str> = SMALL_ASCII.lines().collect();
    let write_with = |line_no: usize, new: &str| {
        let mut l = lines.clone();
        l[line_no - 1] = new;
        std::fs::write(&p, l.join("\n") + "\n").unwrap();
    };
    let line_of = |text: &str| lines.iter().position(|l| *l == text).unwrap() + 1;

    // A bad coordinate.
    let n = line_of("1 0 0");
    write_with(n, "1 0.0.3 0");
    let msg = load_err(&p);
    assert!(msg.contains("garbled.msh"), "{msg}");
    assert!(msg.contains(&format!("section $Nodes, line {n}")), "{msg}");
    assert!(
        msg.contains("'0.0.3'") && msg.contains("y coordinate"),
        "{msg}"
    );

    // A bad element type.
    let n = line_of("3 1 4 1");
    write_with(n, "3 1 44 1");
    let msg = load_err(&p);
    assert!(
        msg.contains(&format!("section $Elements, line {n}")),
        "{msg}"
    );
    assert!(msg.contains("element type"), "{msg}");

    // An element referring to a node tag that does not exist.
    let n = line_of("2 10 30 20 40");
    write_with(n, "2 10 30 20 41");
    let msg = load_err(&p);
    assert!(
        msg.contains("$Elements") && msg.contains("node tag 41"),
        "{msg}"
    );

    // A missing end marker.
    let n = line_of("$EndNodes");
    write_with(n, "$EndNode");
    let msg = load_err(&p);
    assert!(
        msg.contains(&format!("line {n}")) && msg.contains("$EndNodes"),
        "{msg}"
    );

    // Wrong version.
    write_with(2, "2.2 0 8");
    let msg = load_err(&p);
    assert!(msg.contains("line 2") && msg.contains("4.1"), "{msg}");

    // A node count far beyond the file size must not allocate it.
    let n = line_of("2 4 10 40");
    write_with(n, "2 400000000000000 10 40");
    let msg = load_err(&p);
    assert!(
        msg.contains(&format!("line {n}")) && msg.contains("number of nodes"),
        "{msg}"
    );

    // Block counts that disagree with the total.
    write_with(n, "2 5 10 40");
    let msg = load_err(&p);
    assert!(msg.contains(&format!("line {n}")), "{msg}");

    // Unquoted physical name.
    let n = line_of("2 1 \"bottom\"");
    write_with(n, "2 1 bottom");
    let msg = load_err(&p);
    assert!(msg.contains(&format!("$PhysicalNames, line {n}")), "{msg}");

    // Empty file, text that is not MSH, missing file.
    std::fs::write(&p, "").unwrap();
    assert!(load_err(&p).contains("garbled.msh"));
    std::fs::write(&p, "hello world\n").unwrap();
    let msg = load_err(&p);
    assert!(
        msg.contains("line 1") && msg.contains("$MeshFormat"),
        "{msg}"
    );
    let missing = dir.path().join("missing.msh");
    let err = load_msh3(&missing).unwrap_err();
    assert!(matches!(err, MeshFileError::Io { .. }));
    assert!(err.to_string().contains("missing.msh"));
}

#[test]
fn garbled_binary_never_panics() {
    // Deterministic pseudo-random byte corruption of the binary file; every
    // result is fine as long as nothing panics, and corruptions inside the
    // binary size fields must be reported with a byte offset.
    let data = small_binary(false, 8);
    let path = Path::new("corrupt.msh");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut errors = 0;
    for _ in 0..3000 {
        let mut d = data.clone();
        for _ in 0..1 + next() % 3 {
            let i = (next() % d.len() as u64) as usize;
            d[i] = next() as u8;
        }
        if let Err(e) = parse_msh3(path, &d) {
            errors += 1;
            assert!(e.to_string().contains("corrupt.msh"));
        }
    }
    assert!(errors > 100, "only {errors} corruptions detected");
    // The number of node blocks (first size_t after "$Nodes\n") set huge.
    let pos = data.windows(7).position(|w| w == b"$Nodes\n").unwrap() + 7;
    let mut d = data.clone();
    d[pos + 7] = 0x7f;
    let msg = parse_msh3(path, &d).unwrap_err().to_string();
    assert!(msg.contains(&format!("byte offset {pos}")), "{msg}");
    assert!(msg.contains("number of node blocks"), "{msg}");
}

// ---------------------------------------------------------------------------
// VTK
// ---------------------------------------------------------------------------

/// A `.vtu` read back with `vtkio` (its XML reader, independent of the
/// writer's code path): points, cells, and the point / cell arrays by name.
struct ReadVtu {
    points: Vec<f64>,
    connectivity: Vec<u64>,
    offsets: Vec<u64>,
    types: Vec<u8>,
    /// name -> (components, values as f64)
    point: HashMap<String, (usize, Vec<f64>)>,
    cell: HashMap<String, (usize, Vec<f64>)>,
}

fn read_vtu(path: &Path) -> ReadVtu {
    use vtkio::model::{Attribute, DataSet, Piece, VertexNumbers};
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("vtkio: {e}"));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not an UnstructuredGrid")
    };
    assert_eq!(pieces.len(), 1);
    let Piece::Inline(piece) = pieces.into_iter().next().unwrap() else {
        panic!("piece not inline")
    };
    let arrays = |attrs: Vec<Attribute>| {
        attrs
            .into_iter()
            .map(|a| match a {
                Attribute::DataArray(d) => {
                    let nc = d.num_comp();
                    (d.name, (nc, d.data.cast_into::<f64>().unwrap()))
                }
                Attribute::Field { name, .. } => panic!("unexpected field {name}"),
            })
            .collect::<HashMap<_, _>>()
    };
    let (connectivity, offsets) = match piece.cells.cell_verts {
        VertexNumbers::XML {
            connectivity,
            offsets,
        } => (connectivity, offsets),
        VertexNumbers::Legacy { .. } => panic!("legacy cells in XML"),
    };
    ReadVtu {
        points: piece.points.cast_into::<f64>().unwrap(),
        connectivity,
        offsets,
        types: piece.cells.types.iter().map(|&t| t as u8).collect(),
        point: arrays(piece.data.point),
        cell: arrays(piece.data.cell),
    }
}

#[test]
fn vtu_3d_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh = box_tets(0.04, 0.03, 0.02, 2, 1, 3).unwrap();
    for (e, r) in mesh.regions.iter_mut().enumerate() {
        *r = e % 3;
    }
    // Affine deformation x = X + A X.
    let u = |p: &Vector3<f64>| Vector3::new(0.1 * p.z, -0.02 * p.x, -0.05 * p.z);
    let x: Vec<Vector3<f64>> = mesh.nodes.iter().map(|p| p + u(p)).collect();
    let temp: Vec<f64> = (0..mesh.n_nodes())
        .map(|i| 20.0 + i as f64 * 1e-7)
        .collect();
    let strain: Vec<Vector3<f64>> = (0..mesh.n_elements())
        .map(|e| Vector3::new(e as f64, -(e as f64), 1e-300))
        .collect();
    let path = dir.path().join("box.vtu");
    write_vtu(
        &path,
        &mesh,
        Some(&x),
        &[("temperature", Field::Scalar(&temp))],
        &[("strain", Field::Vector3(&strain))],
    )
    .unwrap();
    let xml = std::fs::read_to_string(&path).unwrap();
    assert!(xml.starts_with("<?xml") || xml.starts_with("<VTKFile"));
    assert!(xml.contains("type=\"UnstructuredGrid\""));
    assert!(xml.contains(&format!("NumberOfPoints=\"{}\"", mesh.n_nodes())));
    assert!(xml.contains(&format!("NumberOfCells=\"{}\"", mesh.n_elements())));

    let v = read_vtu(&path);
    let conn: Vec<usize> = v.connectivity.iter().map(|&n| n as usize).collect();
    assert_eq!(conn, mesh.elements);
    let expected: Vec<u64> = (1..=mesh.n_elements() as u64).map(|c| 4 * c).collect();
    assert_eq!(v.offsets, expected);
    assert_eq!(v.types, vec![VTK_TETRA; mesh.n_elements()]);

    assert_eq!(v.points.len(), 3 * mesh.n_nodes());
    for (i, p) in mesh.nodes.iter().enumerate() {
        assert_eq!(&v.points[3 * i..3 * i + 3], p.as_slice(), "point {i}");
    }
    let (nc, disp) = &v.point["displacement"];
    assert_eq!(*nc, 3);
    for (i, p) in mesh.nodes.iter().enumerate() {
        let d = Vector3::new(disp[3 * i], disp[3 * i + 1], disp[3 * i + 2]);
        // u = x - X, computed in floating point from x = X + u.
        let expected = x[i] - p;
        assert_eq!(d, expected, "node {i}");
        assert!((d - u(p)).norm() < 1e-17, "node {i}: {d:?} vs {:?}", u(p));
    }
    assert_eq!(v.point["temperature"], (1, temp), "values written exactly");
    let flat: Vec<f64> = strain.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
    assert_eq!(v.cell["strain"], (3, flat));
    let regions: Vec<f64> = mesh.regions.iter().map(|&r| r as f64).collect();
    assert_eq!(v.cell["region"], (1, regions));
    assert_eq!(v.point.len(), 2);
    assert_eq!(v.cell.len(), 2);
}

#[test]
fn vtu_2d_pads_z() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = rectangle(0.05, 0.03, 3, 2, DiagonalPattern::Symmetric).unwrap();
    let x: Vec<Vector2<f64>> = mesh.nodes.iter().map(|p| p * 1.5).collect();
    let stress: Vec<f64> = (0..3 * mesh.n_elements())
        .map(|i| i as f64 * 0.25)
        .collect();
    let path = dir.path().join("rect.vtu");
    write_vtu(
        &path,
        &mesh,
        Some(&x),
        &[],
        &[(
            "stress",
            Field::Components {
                n_components: 3,
                values: &stress,
            },
        )],
    )
    .unwrap();
    let v = read_vtu(&path);
    assert_eq!(v.points.len(), 3 * mesh.n_nodes());
    assert_eq!(
        v.connectivity
            .iter()
            .map(|&n| n as usize)
            .collect::<Vec<_>>(),
        mesh.elements
    );
    assert_eq!(
        v.offsets.last().copied(),
        Some(3 * mesh.n_elements() as u64)
    );
    assert_eq!(v.types, vec![VTK_TRIANGLE; mesh.n_elements()]);
    for (i, p) in mesh.nodes.iter().enumerate() {
        assert_eq!(&v.points[3 * i..3 * i + 3], &[p.x, p.y, 0.0]);
    }
    let (_, disp) = &v.point["displacement"];
    for (i, p) in mesh.nodes.iter().enumerate() {
        let d = [disp[3 * i], disp[3 * i + 1], disp[3 * i + 2]];
        assert!((d[0] - 0.5 * p.x).abs() < 1e-17 && (d[1] - 0.5 * p.y).abs() < 1e-17);
        assert_eq!(d[2], 0.0);
    }
    assert_eq!(v.cell["stress"], (3, stress));
}

#[test]
fn vtu_errors_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = box_tets(1.0, 1.0, 1.0, 1, 1, 1).unwrap();
    let path = dir.path().join("bad.vtu");
    let short = vec![0.0; mesh.n_nodes() - 1];
    let err = write_vtu(&path, &mesh, None, &[("p", Field::Scalar(&short))], &[]).unwrap_err();
    assert!(
        matches!(
            err,
            VtkError::Length {
                expected: 8,
                found: 7,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("bad.vtu"));
    let mut nan = vec![0.0; mesh.n_elements()];
    nan[3] = f64::NAN;
    let err = write_vtu(&path, &mesh, None, &[], &[("q", Field::Scalar(&nan))]).unwrap_err();
    assert!(matches!(err, VtkError::NonFinite { index: 3, .. }), "{err}");
    let ok = vec![0.0; mesh.n_nodes()];
    let err = write_vtu(
        &path,
        &mesh,
        None,
        &[("a", Field::Scalar(&ok)), ("a", Field::Scalar(&ok))],
        &[],
    )
    .unwrap_err();
    assert!(err.to_string().contains("'a'"), "{err}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no file, no temp file"
    );

    // Overwriting replaces the file whole and leaves no temp file.
    std::fs::write(&path, "old").unwrap();
    write_vtu(&path, &mesh, None, &[], &[]).unwrap();
    assert!(std::fs::read_to_string(&path)
        .unwrap()
        .trim_end()
        .ends_with("</VTKFile>"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // Missing folder: an I/O error naming the path.
    let err = write_vtu(&dir.path().join("no/such/dir.vtu"), &mesh, None, &[], &[]).unwrap_err();
    assert!(matches!(err, VtkError::Io { .. }) && err.to_string().contains("dir.vtu"));
}

#[test]
fn pvd_lists_time_series() {
    let dir = tempfile::tempdir().unwrap();
    let entries: Vec<(f64, PathBuf)> = (0..4)
        .map(|i| (0.125 * i as f64, PathBuf::from(format!("step_{i:04}.vtu"))))
        .collect();
    let path = dir.path().join("series.pvd");
    write_pvd(&path, &entries).unwrap();
    let xml = std::fs::read_to_string(&path).unwrap();
    assert!(xml.contains("type=\"Collection\""));
    let sets: Vec<&str> = xml.lines().filter(|l| l.contains("<DataSet")).collect();
    assert_eq!(sets.len(), entries.len());
    for (line, (t, f)) in sets.iter().zip(&entries) {
        let attr = |a: &str| {
            let k = format!("{a}=\"");
            let i = line.find(&k).unwrap() + k.len();
            line[i..].split('"').next().unwrap().to_string()
        };
        assert_eq!(attr("timestep").parse::<f64>().unwrap(), *t);
        assert_eq!(attr("file"), f.to_str().unwrap());
    }
    let err = write_pvd(&path, &[(f64::INFINITY, PathBuf::from("a.vtu"))]).unwrap_err();
    assert!(err.to_string().contains("series.pvd"));
    // The failed write left the previous file intact.
    assert_eq!(std::fs::read_to_string(&path).unwrap(), xml);
}
