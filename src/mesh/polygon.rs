//! Polygon outlines meshed by constrained Delaunay triangulation (spade).
