//! 1D physically-based models (thesis chapter 2).
