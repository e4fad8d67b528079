//! Single-cell laboratory tests (issue 3).
