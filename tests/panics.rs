//! No panic reachable from input (issue 16): outside test modules the sources
//! call no `unwrap`, and every `expect` stands where a panic is impossible,
//! under an `#[allow(clippy::expect_used, reason = …)]` that says why. The
//! crate denies clippy's `unwrap_used` and `expect_used` outside tests; this
//! checks the same where clippy is not installed.

mod common;

#[test]
fn no_unwrap_and_every_expect_has_its_reason() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = common::rust_files(&root.join("src"));
    let (mut violations, mut expects) = (vec![], 0);
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        // the code before the file's test module
        let lines: Vec<&str> = text
            .lines()
            .take_while(|l| !l.contains("#[cfg(test)]"))
            .collect();
        for (i, line) in lines.iter().enumerate() {
            let code = line.split("//").next().unwrap();
            let at = format!("{}:{}", path.strip_prefix(root).unwrap().display(), i + 1);
            if code.contains(".unwrap()") {
                violations.push(format!("{at}: unwrap"));
            }
            if code.contains(".expect(") {
                expects += 1;
                let before = lines[i.saturating_sub(12)..i].join("\n");
                let reasoned = before.rfind("#[allow(").is_some_and(|a| {
                    let attr = &before[a..];
                    attr.contains("clippy::expect_used") && attr.contains("reason = \"")
                });
                if !reasoned {
                    violations.push(format!("{at}: expect without a reason"));
                }
            }
        }
    }
    assert!(files.len() > 50, "found only {} source files", files.len());
    assert!(violations.is_empty(), "{violations:#?}");
    println!(
        "{} files, {expects} expects, each with its reason",
        files.len()
    );
}
