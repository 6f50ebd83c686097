//! Integration tests on real fixture meshes.
