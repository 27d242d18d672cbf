//! Integration tests of the SVG plot writers (src/output/plot.rs).
//!
//! The SVG text is parsed with a small tag scanner; the checks count the
//! elements that the plots must contain (one polyline per line series,
//! one circle per point, two lines per cross, ...), find the labels in the
//! `<text>` elements, and check the coordinate mapping geometrically
//! (collinearity of a straight line, of an exponential on a log axis,
//! equal scales of the shape plots, band widths proportional to their spans).

use rheograsp::output::plot::{
    write_force_plot, write_line_plot, write_markers_plot, write_shapes_plot, Band, LinePlot,
    MarkerSet, PlotError, Series, SeriesStyle, BAND_COLORS, SERIES_COLORS,
};
use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

/// One SVG element: name, attributes and (for `<text>`) its text content.
#[derive(Debug)]
struct Tag {
    name: String,
    attrs: BTreeMap<String, String>,
    text: String,
}

fn parse_svg(svg: &str) -> Vec<Tag> {
    let mut tags = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        if rest.starts_with('/') || rest.starts_with('?') || rest.starts_with('!') {
            continue;
        }
        let end = rest.find('>').expect("unterminated tag");
        let inner = rest[..end].trim_end_matches('/');
        let after = &rest[end + 1..];
        let name_end = inner
            .find(|c: char| c.is_whitespace())
            .unwrap_or(inner.len());
        let name = inner[..name_end].to_string();
        let mut attrs = BTreeMap::new();
        let mut a = &inner[name_end..];
        while let Some(eq) = a.find("=\"") {
            let key = a[..eq].trim().to_string();
            let v = &a[eq + 2..];
            let close = v.find('"').expect("unterminated attribute");
            attrs.insert(key, v[..close].to_string());
            a = &v[close + 1..];
        }
        let text = if name == "text" {
            let close = after.find("</text>").expect("unterminated text");
            after[..close]
                .trim()
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&apos;", "'")
                .replace("&amp;", "&")
        } else {
            String::new()
        };
        tags.push(Tag { name, attrs, text });
        rest = after;
    }
    tags
}

fn read_tags(path: &Path) -> Vec<Tag> {
    let svg = fs::read_to_string(path).expect("plot file readable");
    assert!(svg.trim_start().starts_with("<svg"), "not an SVG document");
    assert!(
        svg.trim_end().ends_with("</svg>"),
        "SVG document not closed"
    );
    parse_svg(&svg)
}

fn points_of(tag: &Tag) -> Vec<(f64, f64)> {
    tag.attrs["points"]
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

fn polylines(tags: &[Tag]) -> Vec<&Tag> {
    tags.iter().filter(|t| t.name == "polyline").collect()
}

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02X}{g:02X}{b:02X}")
}

fn same_color(attr: &str, c: (u8, u8, u8)) -> bool {
    attr.eq_ignore_ascii_case(&hex(c))
}

fn texts(tags: &[Tag]) -> Vec<String> {
    tags.iter()
        .filter(|t| t.name == "text")
        .map(|t| t.text.clone())
        .collect()
}

fn has_text(tags: &[Tag], s: &str) -> bool {
    texts(tags).iter().any(|t| t == s)
}

/// Largest distance (pixels) of the points from the chord through the
/// first and last point.
fn max_deviation_from_chord(p: &[(f64, f64)]) -> f64 {
    let (a, b) = (p[0], p[p.len() - 1]);
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    p.iter()
        .map(|q| ((q.0 - a.0) * dy - (q.1 - a.1) * dx).abs() / len)
        .fold(0.0, f64::max)
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

fn dir_entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn sample_plot() -> LinePlot {
    let x50 = linspace(0.0, 40.0, 50);
    let x30 = linspace(5.0, 35.0, 30);
    LinePlot {
        title: "Sample & <test>".into(),
        x_label: "time t (s)".into(),
        y_label: "force (N)".into(),
        series: vec![
            // a straight line: must map to collinear pixels
            Series::line(
                "straight",
                x50.clone(),
                x50.iter().map(|x| 2.0 * x + 1.0).collect(),
            ),
            Series::line(
                "sine",
                x30.clone(),
                x30.iter().map(|x| 30.0 * (x / 5.0).sin()).collect(),
            ),
            Series::points("measured", linspace(0.0, 36.0, 10), vec![10.0; 10]),
        ],
        vertical_bands: vec![
            Band {
                label: "push".into(),
                x0: 0.0,
                x1: 10.0,
            },
            Band {
                label: "hold".into(),
                x0: 10.0,
                x1: 30.0,
            },
            Band {
                label: "recover".into(),
                x0: 30.0,
                x1: 40.0,
            },
        ],
        log_y: false,
    }
}

#[test]
fn line_plot_contains_series_bands_and_labels() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("line.svg");
    let plot = sample_plot();
    write_line_plot(&path, &plot).unwrap();
    let tags = read_tags(&path);

    // exactly one data polyline per Line series, with all its points
    let pl = polylines(&tags);
    assert_eq!(pl.iter().filter(|t| points_of(t).len() == 50).count(), 1);
    assert_eq!(pl.iter().filter(|t| points_of(t).len() == 30).count(), 1);
    let straight = pl.iter().find(|t| points_of(t).len() == 50).unwrap();
    assert!(same_color(&straight.attrs["stroke"], SERIES_COLORS[0]));
    let sine = pl.iter().find(|t| points_of(t).len() == 30).unwrap();
    assert!(same_color(&sine.attrs["stroke"], SERIES_COLORS[1]));
    // y = 2x + 1 is a straight line in pixels too, rising (pixel y decreasing)
    let p = points_of(straight);
    assert!(max_deviation_from_chord(&p) <= 1.0, "line not straight");
    assert!(p.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 < w[0].1));

    // Points series: 10 circles in its colour, plus one legend circle
    let circles = tags
        .iter()
        .filter(|t| t.name == "circle" && same_color(&t.attrs["fill"], SERIES_COLORS[2]))
        .count();
    assert_eq!(circles, 10 + 1);

    // bands: one filled rectangle each, widths proportional to the spans 10:20:10
    let widths: Vec<f64> = BAND_COLORS[..3]
        .iter()
        .map(|&c| {
            let r: Vec<&Tag> = tags
                .iter()
                .filter(|t| t.name == "rect" && same_color(&t.attrs["fill"], c))
                .collect();
            assert_eq!(r.len(), 1, "one rectangle per band");
            r[0].attrs["width"].parse::<f64>().unwrap()
        })
        .collect();
    assert!(widths[0] > 50.0);
    assert!((widths[1] / widths[0] - 2.0).abs() < 0.03, "{widths:?}");
    assert!((widths[2] / widths[0] - 1.0).abs() < 0.03, "{widths:?}");

    // labels: title (escaped in the file, unescaped here), axes, legend, bands
    let svg = fs::read_to_string(&path).unwrap();
    assert!(svg.contains("Sample &amp; &lt;test&gt;"));
    for s in [
        "time t (s)",
        "force (N)",
        "straight",
        "sine",
        "measured",
        "push",
        "hold",
        "recover",
    ] {
        assert!(
            has_text(&tags, s),
            "missing text '{s}' in {:?}",
            texts(&tags)
        );
    }
}

#[test]
fn log_axis_maps_exponential_to_straight_line() {
    let dir = tempfile::tempdir().unwrap();
    let x = linspace(0.0, 4.0, 9);
    let y: Vec<f64> = x.iter().map(|x| 10f64.powf(*x)).collect();
    let mut plot = LinePlot {
        title: "log".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        series: vec![Series::line("exp", x, y)],
        vertical_bands: vec![],
        log_y: true,
    };
    let path = dir.path().join("log.svg");
    write_line_plot(&path, &plot).unwrap();
    let tags = read_tags(&path);
    let line = polylines(&tags)
        .into_iter()
        .find(|t| points_of(t).len() == 9)
        .expect("data polyline");
    assert!(max_deviation_from_chord(&points_of(line)) <= 1.0);

    // the same data on a linear axis is far from straight
    plot.log_y = false;
    let lin = dir.path().join("lin.svg");
    write_line_plot(&lin, &plot).unwrap();
    let tags = read_tags(&lin);
    let line = polylines(&tags)
        .into_iter()
        .find(|t| points_of(t).len() == 9)
        .unwrap();
    assert!(max_deviation_from_chord(&points_of(line)) > 50.0);

    // non-positive values are rejected on a log axis
    plot.log_y = true;
    plot.series[0].y[3] = 0.0;
    let bad = dir.path().join("bad.svg");
    let err = write_line_plot(&bad, &plot).unwrap_err();
    assert!(matches!(err, PlotError::InvalidData { .. }));
    assert!(!bad.exists());
}

#[test]
fn invalid_line_data_is_rejected_without_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.svg");
    let mut cases: Vec<(LinePlot, &str)> = Vec::new();

    let mut p = sample_plot();
    p.series[1].y.pop();
    cases.push((p, "29 y values"));
    let mut p = sample_plot();
    p.series[0].x.clear();
    p.series[0].y.clear();
    cases.push((p, "empty"));
    let mut p = sample_plot();
    p.series[2].y[4] = f64::NAN;
    cases.push((p, "not finite"));
    let mut p = sample_plot();
    p.series[0].x[0] = f64::INFINITY;
    cases.push((p, "not finite"));
    let mut p = sample_plot();
    p.series.clear();
    cases.push((p, "no series"));
    let mut p = sample_plot();
    p.vertical_bands[1].x1 = p.vertical_bands[1].x0;
    cases.push((p, "x0 < x1"));

    for (plot, needle) in cases {
        let err = write_line_plot(&path, &plot).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, PlotError::InvalidData { .. }), "{msg}");
        assert!(msg.contains("bad.svg"), "error must name the file: {msg}");
        assert!(msg.contains(needle), "'{msg}' should mention '{needle}'");
        assert!(!path.exists());
    }
    assert!(
        dir_entries(dir.path()).is_empty(),
        "nothing may be left behind"
    );
}

#[test]
fn force_plot_has_two_curves_and_phase_bands() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("force.svg");
    let t = linspace(0.0, 250.0, 101);
    let bottom: Vec<f64> = t.iter().map(|t| (t / 30.0).min(1.0) * 5.0).collect();
    let pusher: Vec<f64> = bottom.iter().map(|f| -f).collect();
    let phases = vec![
        ("push".to_string(), 0.0, 28.87),
        ("hold".to_string(), 28.87, 210.93),
        ("recover".to_string(), 210.93, 250.0),
    ];
    write_force_plot(&path, &t, &bottom, &pusher, &phases, "sweets-1-dual").unwrap();
    let tags = read_tags(&path);
    let data: Vec<&Tag> = polylines(&tags)
        .into_iter()
        .filter(|t| points_of(t).len() == 101)
        .collect();
    assert_eq!(data.len(), 2);
    // the pusher force is the mirror image of the bottom force about y = 0
    let (a, b) = (points_of(data[0]), points_of(data[1]));
    let sums: Vec<f64> = a.iter().zip(&b).map(|(p, q)| p.1 + q.1).collect();
    let (lo, hi) = sums
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &s| (l.min(s), h.max(s)));
    assert!(hi - lo <= 2.0, "mirror curves must have constant pixel sum");
    for s in [
        "sweets-1-dual",
        "push",
        "hold",
        "recover",
        "time t (s)",
        "force (N)",
    ] {
        assert!(has_text(&tags, s), "missing '{s}'");
    }
    let band_rects = tags
        .iter()
        .filter(|t| {
            t.name == "rect" && BAND_COLORS.iter().any(|&c| same_color(&t.attrs["fill"], c))
        })
        .count();
    assert_eq!(band_rects, 3);

    // pusher force may be omitted
    let only = dir.path().join("only.svg");
    write_force_plot(&only, &t, &bottom, &[], &phases, "bottom only").unwrap();
    let tags = read_tags(&only);
    assert_eq!(
        polylines(&tags)
            .iter()
            .filter(|t| points_of(t).len() == 101)
            .count(),
        1
    );

    // mismatched lengths are rejected
    let bad = dir.path().join("bad.svg");
    assert!(matches!(
        write_force_plot(&bad, &t, &bottom[..100], &pusher, &phases, "x"),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(matches!(
        write_force_plot(&bad, &t, &bottom, &pusher[..3], &phases, "x"),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(matches!(
        write_force_plot(&bad, &[], &[], &[], &phases, "x"),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(!bad.exists());
}

/// Unit square split into two triangles.
fn square() -> (Vec<[usize; 3]>, Vec<[f64; 2]>) {
    (
        vec![[0, 1, 2], [0, 2, 3]],
        vec![[0.0, 0.0], [0.05, 0.0], [0.05, 0.05], [0.0, 0.05]],
    )
}

#[test]
fn shapes_plot_overlays_wireframes_with_equal_scales() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shapes.svg");
    let (tris, nodes) = square();
    // held: squashed to 80 % height and widened 10 %; final: 95 % height
    let held: Vec<[f64; 2]> = nodes.iter().map(|p| [1.1 * p[0], 0.8 * p[1]]).collect();
    let fin: Vec<[f64; 2]> = nodes.iter().map(|p| [p[0], 0.95 * p[1]]).collect();
    let shapes = vec![
        ("initial".to_string(), nodes.clone()),
        ("held".to_string(), held),
        ("final".to_string(), fin),
    ];
    write_shapes_plot(&path, "shapes of red-08", &tris, &shapes).unwrap();
    let tags = read_tags(&path);

    let closed: Vec<&Tag> = polylines(&tags)
        .into_iter()
        .filter(|t| points_of(t).len() == 4)
        .collect();
    assert_eq!(
        closed.len(),
        2 * 2,
        "one closed polyline per triangle of the first and last shape"
    );
    for (k, &color) in SERIES_COLORS.iter().take(3).enumerate() {
        let mine: Vec<&&Tag> = closed
            .iter()
            .filter(|t| same_color(&t.attrs["stroke"], color))
            .collect();
        let expected = if k == 1 { 0 } else { 2 };
        assert_eq!(mine.len(), expected, "shape {k}: full mesh only first/last");
        for t in mine {
            let p = points_of(t);
            assert_eq!(p[0], p[3], "triangle outline closed");
        }
    }
    for s in [
        "shapes of red-08",
        "initial",
        "held",
        "final",
        "x (m)",
        "y (m)",
    ] {
        assert!(has_text(&tags, s), "missing '{s}'");
    }

    // equal scales: the initial square is a square in pixels
    let first = points_of(
        closed
            .iter()
            .find(|t| same_color(&t.attrs["stroke"], SERIES_COLORS[0]))
            .unwrap(),
    );
    // triangle (0,0) (0.05,0) (0.05,0.05): horizontal then vertical edge
    let w = (first[1].0 - first[0].0).abs();
    let h = (first[2].1 - first[1].1).abs();
    assert!(w > 100.0, "square too small: {w}");
    assert!((w - h).abs() <= 2.0, "unequal scales: {w} x {h}");
}

/// A structured `nx × ny` grid of the rectangle `[0, w] × [0, h]`, each
/// cell split into two triangles: (nodes, triangles). Its boundary has
/// `2 (nx + ny)` nodes.
fn grid(nx: usize, ny: usize, w: f64, h: f64) -> (Vec<[f64; 2]>, Vec<[usize; 3]>) {
    let id = |i: usize, j: usize| j * (nx + 1) + i;
    let mut nodes = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            nodes.push([w * i as f64 / nx as f64, h * j as f64 / ny as f64]);
        }
    }
    let mut tris = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (nodes, tris)
}

#[test]
fn shapes_plot_draws_outlines_and_two_full_meshes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shapes7.svg");
    let (nx, ny) = (12, 5);
    let (nodes, tris) = grid(nx, ny, 0.06, 0.025);
    let n_boundary = 2 * (nx + ny);
    // seven instants: squashed progressively, then recovering
    let squash = [1.0, 0.9, 0.8, 0.75, 0.8, 0.9, 0.95];
    let shapes: Vec<(String, Vec<[f64; 2]>)> = squash
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let pts = nodes
                .iter()
                .map(|p| [p[0] * (1.0 + 0.5 * (1.0 - s)), p[1] * s])
                .collect();
            (format!("t{k}"), pts)
        })
        .collect();
    write_shapes_plot(&path, "seven instants", &tris, &shapes).unwrap();
    let tags = read_tags(&path);
    let lines = polylines(&tags);
    for (k, &color) in SERIES_COLORS.iter().take(7).enumerate() {
        let mine: Vec<&&Tag> = lines
            .iter()
            .filter(|t| same_color(&t.attrs["stroke"], color))
            .collect();
        let outlines: Vec<Vec<(f64, f64)>> = mine
            .iter()
            .map(|t| points_of(t))
            .filter(|p| p.len() == n_boundary + 1)
            .collect();
        assert_eq!(outlines.len(), 1, "instant {k}: one outline");
        let o = &outlines[0];
        assert_eq!(o[0], o[n_boundary], "instant {k}: outline closed");
        let mut distinct: Vec<(i64, i64)> = o[..n_boundary]
            .iter()
            .map(|p| ((p.0 * 100.0).round() as i64, (p.1 * 100.0).round() as i64))
            .collect();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(
            distinct.len(),
            n_boundary,
            "instant {k}: boundary nodes once each"
        );
        // consecutive outline points are one cell edge apart (a walk along the boundary)
        let xs: Vec<f64> = o.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = o.iter().map(|p| p.1).collect();
        let span = |v: &[f64]| {
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        let (dx, dy) = (span(&xs) / nx as f64, span(&ys) / ny as f64);
        for w in o.windows(2) {
            let (ex, ey) = ((w[1].0 - w[0].0).abs(), (w[1].1 - w[0].1).abs());
            let along_x = (ex - dx).abs() < 1.0 && ey < 1.0;
            let along_y = ex < 1.0 && (ey - dy).abs() < 1.0;
            assert!(along_x || along_y, "instant {k}: jump {w:?}");
        }
        let triangles = mine.iter().filter(|t| points_of(t).len() == 4).count();
        let expected = if k == 0 || k == 6 { tris.len() } else { 0 };
        assert_eq!(
            triangles, expected,
            "instant {k}: full mesh only first and last"
        );
        assert!(has_text(&tags, &format!("t{k}")), "legend t{k}");
    }
}

#[test]
fn tall_shape_keeps_equal_scales() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tall.svg");
    // a 10 mm x 80 mm rectangle: much taller than the canvas ratio
    let nodes = vec![[0.0, 0.0], [0.01, 0.0], [0.01, 0.08], [0.0, 0.08]];
    let tris = vec![[0, 1, 2], [0, 2, 3]];
    write_shapes_plot(&path, "tall", &tris, &[("tall".to_string(), nodes)]).unwrap();
    let tags = read_tags(&path);
    let t = polylines(&tags)
        .into_iter()
        .find(|t| points_of(t).len() == 4)
        .map(points_of)
        .unwrap();
    let w = (t[1].0 - t[0].0).abs();
    let h = (t[2].1 - t[1].1).abs();
    assert!(h > 300.0 && h < 640.0, "{h}");
    assert!((h / w - 8.0).abs() < 0.35, "aspect {w} x {h}");
}

#[test]
fn shapes_plot_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.svg");
    let (tris, nodes) = square();
    let ok = vec![("a".to_string(), nodes.clone())];
    let short = vec![
        ("a".to_string(), nodes.clone()),
        ("b".to_string(), nodes[..3].to_vec()),
    ];
    let mut nan = nodes.clone();
    nan[2][1] = f64::NAN;
    type Shapes = Vec<(String, Vec<[f64; 2]>)>;
    let cases: Vec<(Vec<[usize; 3]>, Shapes)> = vec![
        (vec![[0, 1, 4]], ok.clone()),
        (vec![], ok.clone()),
        (tris.clone(), vec![]),
        (tris.clone(), short),
        (tris.clone(), vec![("n".to_string(), nan)]),
    ];
    for (t, s) in cases {
        let e = write_shapes_plot(&path, "bad", &t, &s).unwrap_err();
        assert!(matches!(e, PlotError::InvalidData { .. }), "{e}");
        assert!(e.to_string().contains("bad.svg"));
    }
    assert!(dir_entries(dir.path()).is_empty());
}

#[test]
fn markers_plot_points_and_crosses() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("markers.svg");
    let measured: Vec<[f64; 2]> = (0..5).map(|i| [0.01 * i as f64, 0.02]).collect();
    let fitted: Vec<[f64; 2]> = measured
        .iter()
        .map(|p| [p[0] + 0.001, p[1] - 0.001])
        .collect();
    let measured2: Vec<[f64; 2]> = (0..4).map(|i| [0.01 * i as f64, 0.05]).collect();
    let fitted2 = measured2.clone();
    let sets = vec![
        MarkerSet {
            label: "held".into(),
            measured,
            fitted,
        },
        MarkerSet {
            label: "final".into(),
            measured: measured2,
            fitted: fitted2,
        },
    ];
    write_markers_plot(&path, "markers red-08", &sets).unwrap();
    let tags = read_tags(&path);
    for (k, n) in [(0usize, 5usize), (1, 4)] {
        let c = SERIES_COLORS[k];
        let circles = tags
            .iter()
            .filter(|t| t.name == "circle" && same_color(&t.attrs["fill"], c))
            .count();
        assert_eq!(circles, n + 1, "set {k}: measured markers + legend");
        let cross_lines = tags
            .iter()
            .filter(|t| t.name == "line" && same_color(&t.attrs["stroke"], c))
            .count();
        assert_eq!(
            cross_lines,
            2 * (n + 1),
            "set {k}: two strokes per cross + legend"
        );
    }
    for s in [
        "markers red-08",
        "held measured",
        "held fitted",
        "final measured",
        "final fitted",
    ] {
        assert!(has_text(&tags, s), "missing '{s}'");
    }

    let bad = dir.path().join("bad.svg");
    let mut sets2 = sets.clone();
    sets2[1].fitted.pop();
    let e = write_markers_plot(&bad, "x", &sets2).unwrap_err();
    assert!(matches!(e, PlotError::InvalidData { .. }));
    assert!(e.to_string().contains("4 measured but 3 fitted"), "{e}");
    assert!(matches!(
        write_markers_plot(&bad, "x", &[]),
        Err(PlotError::InvalidData { .. })
    ));
    let mut sets3 = sets;
    sets3[0].measured[0][0] = f64::NAN;
    assert!(write_markers_plot(&bad, "x", &sets3).is_err());
    assert!(!bad.exists());
}

#[test]
fn failed_write_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let plot = sample_plot();

    // target is an existing directory: the rename must fail, the temp file
    // must be removed
    let target = dir.path().join("adir.svg");
    fs::create_dir(&target).unwrap();
    let e = write_line_plot(&target, &plot).unwrap_err();
    assert!(matches!(e, PlotError::Io { .. }), "{e}");
    assert!(e.to_string().contains("adir.svg"));
    assert_eq!(dir_entries(dir.path()), vec!["adir.svg".to_string()]);
    assert!(dir_entries(&target).is_empty());

    // folder does not exist
    let missing = dir.path().join("no_such_dir").join("p.svg");
    assert!(matches!(
        write_line_plot(&missing, &plot),
        Err(PlotError::Io { .. })
    ));
    assert_eq!(dir_entries(dir.path()), vec!["adir.svg".to_string()]);

    // an existing plot survives a failed (invalid) rewrite unchanged, and
    // is replaced whole by a valid one
    let path = dir.path().join("keep.svg");
    write_line_plot(&path, &plot).unwrap();
    let before = fs::read_to_string(&path).unwrap();
    let mut bad = plot.clone();
    bad.series[0].y.pop();
    assert!(write_line_plot(&path, &bad).is_err());
    assert_eq!(fs::read_to_string(&path).unwrap(), before);
    let mut other = plot.clone();
    other.title = "second version".into();
    other.series[0].style = SeriesStyle::Crosses;
    write_line_plot(&path, &other).unwrap();
    let tags = read_tags(&path);
    assert!(has_text(&tags, "second version"));
    assert!(!has_text(&tags, "Sample & <test>"));
    assert_eq!(
        dir_entries(dir.path()),
        vec!["adir.svg".to_string(), "keep.svg".to_string()]
    );
}
