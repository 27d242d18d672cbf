//! Structured boxes split into tetrahedra.
