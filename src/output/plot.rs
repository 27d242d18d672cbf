//! SVG plots of force curves and shapes.
