//! The source folders are layers (`src/lib.rs`): each imports only the folders
//! before it in `LAYERS`. Checked on the source text: every `crate::FOLDER` in
//! code (not in comments) of a file under `src/` must name its own folder or an
//! earlier one. The one exception `lib.rs` states: a guess may be a saved shape.

mod common;

const LAYERS: [&str; 10] = [
    "numerics",
    "error",
    "physics",
    "discretization",
    "scene",
    "model",
    "jobs",
    "files",
    "sweep",
    "cli",
];

/// `(file, folder it may import although later)`.
const EXCEPTIONS: [(&str, &str); 2] = [("src/jobs/guess.rs", "files"), ("src/jobs/surface_guess.rs", "files")];

#[test]
fn every_folder_imports_only_the_layers_before_it() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = common::rust_files(&root.join("src"));
    let rank = |name: &str| LAYERS.iter().position(|l| *l == name);
    let mut violations = vec![];
    let mut checked = 0;
    for path in files {
        let rel = path
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let first = rel
            .trim_start_matches("src/")
            .split('/')
            .next()
            .unwrap()
            .trim_end_matches(".rs");
        let Some(own) = rank(first) else {
            assert!(
                matches!(first, "main" | "lib"),
                "{rel} is in no layer: add its folder to LAYERS"
            );
            continue;
        };
        checked += 1;
        for (i, line) in std::fs::read_to_string(&path).unwrap().lines().enumerate() {
            let code = line.split("//").next().unwrap();
            for (at, _) in code.match_indices("crate::") {
                let name: String = code[at + 7..]
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                    .collect();
                let allowed = EXCEPTIONS.iter().any(|(f, l)| *f == rel && *l == name);
                if rank(&name).is_some_and(|r| r > own) && !allowed {
                    violations.push(format!("{rel}:{}: {first} imports {name}", i + 1));
                }
            }
        }
    }
    assert!(checked > 40, "only {checked} files found");
    assert!(violations.is_empty(), "{violations:#?}");
}
