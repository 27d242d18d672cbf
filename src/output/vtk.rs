//! VTK XML (.vtu + .pvd) export for ParaView.
