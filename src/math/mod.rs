//! The numerical vocabulary under every other module: in-place linear-algebra kernels
//! (products, triangular solves, checked SVD) that keep an update allocation-free.

pub mod frames;
pub mod linalg;
