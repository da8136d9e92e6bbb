//! Links libtorch so that CUDA is found (see `link_libtorch.rs`).
include!("link_libtorch.rs");
