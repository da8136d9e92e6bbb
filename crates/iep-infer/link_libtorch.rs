// tch's advice for CUDA: link libtorch itself with `--no-as-needed`, so that its CUDA part is
// loaded (and `Cuda::is_available()` can be true) when the linked libtorch has one. tch's own
// build script does this only for tch's targets, and link arguments reach only the package
// whose build script prints them: so every package with binaries that run models (iep-infer,
// iep-viewer) includes this file as its build script.
fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
        println!("cargo:rustc-link-arg=-ltorch");
    }
}
