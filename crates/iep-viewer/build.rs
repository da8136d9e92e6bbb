//! Links libtorch so that CUDA is found (shared with iep-infer; see its `link_libtorch.rs`).
include!("../iep-infer/link_libtorch.rs");
