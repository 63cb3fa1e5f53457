//! No panic reachable from input (issue 16): outside test modules the sources
//! call no `unwrap`, and every `expect` stands where a panic is impossible,
//! under an `#[allow(clippy::expect_used, reason = …)]` that says why. The
//! crate denies clippy's `unwrap_used` and `expect_used` outside tests; this
//! checks the same where clippy is not installed.
//!
//! A file's test module is the item `#[cfg(test)] mod NAME { … }` up to its
//! closing brace; everything else is checked, the `#[cfg(test)]` items before
//! it included (an extern block's test-only functions, a test-only method).

mod common;

/// The numbered lines (from 1) of `text` outside its test modules.
fn production(text: &str) -> Vec<(usize, &str)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = vec![];
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() == "#[cfg(test)]" {
            // the item the attribute is on: past further attributes and blank lines
            let mut j = i + 1;
            while j < lines.len()
                && (lines[j].trim().is_empty() || lines[j].trim().starts_with("#["))
            {
                j += 1;
            }
            let item = lines.get(j).map_or("", |l| l.trim());
            let module =
                (item.starts_with("mod ") || item.starts_with("pub mod ")) && item.ends_with('{');
            if module {
                i = end_of_block(&lines, j) + 1;
                continue;
            }
        }
        out.push((i + 1, lines[i]));
        i += 1;
    }
    out
}

/// The code of `line`: without its comment and the contents of its string and
/// character literals (whose braces are no code).
fn code(line: &str) -> String {
    let mut out = String::new();
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                // to the closing quote, escapes included
                while let Some(d) = chars.next() {
                    if d == '\\' {
                        chars.next();
                    } else if d == '"' {
                        break;
                    }
                }
                out.push_str("\"\"");
            }
            '\'' => {
                // a character literal ('{', '\n') or a lifetime ('a)
                let rest: String = chars.clone().take(3).collect();
                let literal = rest.starts_with('\\') && rest.contains('\'')
                    || rest.chars().nth(1) == Some('\'');
                if literal {
                    while let Some(d) = chars.next() {
                        if d == '\\' {
                            chars.next();
                        } else if d == '\'' {
                            break;
                        }
                    }
                }
                out.push('\'');
            }
            '/' if chars.peek() == Some(&'/') => break,
            _ => out.push(c),
        }
    }
    out
}

/// The index of the line that closes the block opened on line `start`.
fn end_of_block(lines: &[&str], start: usize) -> usize {
    let mut depth = 0i64;
    for (k, line) in lines.iter().enumerate().skip(start) {
        for c in code(line).chars() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                _ => {}
            }
        }
        if depth == 0 {
            return k;
        }
    }
    panic!("the block opened on line {} never closes", start + 1)
}

/// The violations in the file `label` with the text `text`: an `unwrap` in its
/// production code, an `expect` there without its reason; and how many
/// `expect`s it has there.
fn violations(label: &str, text: &str) -> (Vec<String>, usize) {
    let all: Vec<&str> = text.lines().collect();
    let (mut out, mut expects) = (vec![], 0);
    for (n, line) in production(text) {
        let code = line.split("//").next().unwrap_or("");
        let at = format!("{label}:{n}");
        if code.contains(".unwrap()") {
            out.push(format!("{at}: unwrap"));
        }
        if code.contains(".expect(") {
            expects += 1;
            let before = all[(n - 1).saturating_sub(12)..n - 1].join("\n");
            let reasoned = before.rfind("#[allow(").is_some_and(|a| {
                let attr = &before[a..];
                attr.contains("clippy::expect_used") && attr.contains("reason = \"")
            });
            if !reasoned {
                out.push(format!("{at}: expect without a reason"));
            }
        }
    }
    (out, expects)
}

#[test]
fn no_unwrap_and_every_expect_has_its_reason() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = common::rust_files(&root.join("src"));
    let (mut all, mut expects) = (vec![], 0);
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let label = path.strip_prefix(root).unwrap().display().to_string();
        let (v, e) = violations(&label, &text);
        all.extend(v);
        expects += e;
    }
    assert!(files.len() > 50, "found only {} source files", files.len());
    assert!(all.is_empty(), "{all:#?}");
    println!(
        "{} files, {expects} expects, each with its reason",
        files.len()
    );
}

/// The production code checked reaches past a `#[cfg(test)]` that is not the
/// test module (the extern block of `src/files/h5.rs`, a test-only method of
/// `src/numerics/neb/saddle_free.rs`) up to the real `mod tests`: an `unwrap`
/// or a bare `expect` planted there in a copy of the file is found; one
/// planted inside the test module is not.
#[test]
fn an_unwrap_planted_between_a_test_only_item_and_the_test_module_is_found() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for file in ["src/files/h5.rs", "src/numerics/neb/saddle_free.rs"] {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let first = lines
            .iter()
            .position(|l| l.contains("#[cfg(test)]"))
            .unwrap();
        let module = lines
            .windows(2)
            .position(|w| w[0] == "#[cfg(test)]" && w[1].starts_with("mod tests"))
            .unwrap();
        assert!(
            module > first + 1,
            "{file}: the first #[cfg(test)] is the test module"
        );
        let (clean, _) = violations(file, &text);
        assert!(clean.is_empty(), "{clean:?}");
        // planted in production code after the first #[cfg(test)] (at the
        // line after it, and just before the test module), and in the module
        for (at, plant, found) in [
            (first + 2, "    let _planted = Some(1).unwrap();", true),
            (module, "fn planted() -> u8 { Some(1).unwrap() }", true),
            (
                module,
                "fn planted() -> u8 { Some(1).expect(\"one\") }",
                true,
            ),
            (
                module + 3,
                "    fn planted() -> u8 { Some(1).unwrap() }",
                false,
            ),
        ] {
            let mut copy = lines.clone();
            copy.insert(at, plant);
            let (v, _) = violations(file, &copy.join("\n"));
            let here = format!("{file}:{}", at + 1);
            assert_eq!(
                v.iter().any(|x| x.starts_with(&format!("{here}:"))),
                found,
                "{plant:?} at {here}: {v:?}"
            );
            assert_eq!(v.len(), usize::from(found), "{v:?}");
        }
    }
}
