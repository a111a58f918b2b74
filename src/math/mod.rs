//! The numerical vocabulary under every other module: in-place linear-algebra kernels
//! (products, triangular solves, checked SVD, bases from a complete orthogonal
//! decomposition) that keep an update allocation-free.

pub mod cod;

pub mod frames;
pub mod linalg;
