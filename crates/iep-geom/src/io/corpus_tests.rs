//! The regression corpus, `tests/corpus/`: small real files that once broke a reader or that
//! pin a decision (a fuzz finding becomes one). `ok_*` files must load, `err_*` files must be
//! an error that names the file; none may panic.

use super::load_mesh;

#[test]
fn every_corpus_file_loads_or_fails_as_its_name_says() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/corpus");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("ok_") {
            let mesh = load_mesh(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(mesh.face_count() > 0, "{name}");
        } else if name.starts_with("err_") {
            let error = load_mesh(&path)
                .err()
                .unwrap_or_else(|| panic!("{name} loaded"));
            let message = error.to_string();
            assert!(message.contains(&name), "{name}: {message}");
            // One readable line: no parser internals.
            assert!(
                !message.contains('\n')
                    && !message.contains("\\n")
                    && !message.contains("ParseError"),
                "{name}: {message:?}"
            );
        } else {
            continue;
        }
        seen += 1;
    }
    assert!(seen >= 9, "only {seen} corpus files");
}
