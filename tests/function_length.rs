//! No function in `src/` is longer than [`MAX`] lines (issue 38), but the
//! listed exceptions: schema writers that are one statement per dataset
//! ([`SCHEMA_WRITERS`], also named in `docs/source-layout.md`; the test fails
//! where one of them is at most [`MAX`] lines, so that it leaves the list).
//!
//! A function is counted on the code without comments and literals
//! (`common::source::code`): from the line of its `fn` to the line of the
//! brace that closes its body, both included; a nested function counts in
//! its own right and inside its parent. Trait methods without a body are not
//! functions here. The counter is tested on planted texts.

mod common;

/// The most lines a function may have.
const MAX: usize = 100;

/// `(file below src/, function)`: writers of one HDF5 group whose body is one
/// statement per dataset or attribute, in the order the file holds them.
const SCHEMA_WRITERS: [(&str, &str); 2] = [
    ("files/branchfile.rs", "write_branch_group"),
    ("files/checkpointfile.rs", "fill"),
];

/// Each function of the source text `text`: its name, the line of its `fn`
/// (from 1) and its length in lines.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let code: Vec<char> = common::source::code(text).chars().collect();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    // the line of each character
    let mut line = Vec::with_capacity(code.len());
    let mut l = 1;
    for &c in &code {
        line.push(l);
        if c == '\n' {
            l += 1;
        }
    }
    let mut out = vec![];
    for i in 0..code.len() {
        let keyword = code[i..].starts_with(&['f', 'n'])
            && (i == 0 || !ident(code[i - 1]))
            && code.get(i + 2).is_some_and(|c| c.is_whitespace());
        if !keyword {
            continue;
        }
        // the name, then the body's opening brace (or `;`: no body)
        let mut j = i + 2;
        while j < code.len() && code[j].is_whitespace() {
            j += 1;
        }
        let start = j;
        while j < code.len() && ident(code[j]) {
            j += 1;
        }
        if j == start {
            continue;
        }
        let name: String = code[start..j].iter().collect();
        let mut depth = 0i64;
        while j < code.len() {
            match code[j] {
                '(' | '[' => depth += 1,
                ')' | ']' => depth -= 1,
                '{' | ';' if depth == 0 => break,
                _ => {}
            }
            j += 1;
        }
        if j == code.len() || code[j] == ';' {
            continue;
        }
        let mut braces = 0i64;
        let mut k = j;
        while k < code.len() {
            match code[k] {
                '{' => braces += 1,
                '}' => {
                    braces -= 1;
                    if braces == 0 {
                        break;
                    }
                }
                _ => {}
            }
            k += 1;
        }
        let end = line.get(k).copied().unwrap_or(l);
        out.push((name, line[i], end - line[i] + 1));
    }
    out
}

/// `(file below src/, function, lines)` of every function over [`MAX`] lines.
fn long_functions() -> Vec<(String, String, usize)> {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = vec![];
    for path in common::rust_files(&src) {
        let text = std::fs::read_to_string(&path).expect("a source file");
        let rel = path
            .strip_prefix(&src)
            .expect("below src/")
            .to_string_lossy()
            .replace('\\', "/");
        for (name, _, lines) in functions(&text) {
            if lines > MAX {
                out.push((rel.clone(), name, lines));
            }
        }
    }
    out
}

#[test]
fn no_function_is_over_the_limit_but_the_listed_ones() {
    let long = long_functions();
    let listed = |f: &str, n: &str| SCHEMA_WRITERS.iter().any(|(lf, ln)| *lf == f && *ln == n);
    let over: Vec<String> = long
        .iter()
        .filter(|(f, n, _)| !listed(f, n))
        .map(|(f, n, l)| format!("src/{f}: fn {n} has {l} lines (at most {MAX})"))
        .collect();
    assert!(over.is_empty(), "{}", over.join("\n"));
    // every listed function is still long: the list holds no function split
    // or gone
    let stale: Vec<String> = SCHEMA_WRITERS
        .iter()
        .filter(|(f, n)| !long.iter().any(|(lf, ln, _)| lf == f && ln == n))
        .map(|(f, n)| format!("src/{f}: fn {n} is listed but not over {MAX} lines"))
        .collect();
    assert!(stale.is_empty(), "{}", stale.join("\n"));
}

/// A function named `name` of `body` lines of code between its `fn` line and
/// its closing brace's.
fn planted(name: &str, body: usize) -> String {
    let mut s = format!("pub fn {name}(x: [f64; 2]) -> f64 {{\n");
    for k in 0..body {
        s += &format!("    let _v{k} = x[0]; // {{ not a brace\n");
    }
    s += "    \"}\".len() as f64\n}\n";
    s
}

#[test]
fn the_counter_finds_a_planted_long_function_and_only_it() {
    // 98 + 3 lines = 101 (too long), 97 + 3 = 100 (just within)
    let text = format!(
        "trait T {{\n    fn declared(&self);\n}}\nimpl S {{\n{}{}}}\n",
        planted("long", 98),
        planted("short", 97)
    );
    let found = functions(&text);
    let length = |n: &str| found.iter().find(|(f, _, _)| f == n).map(|f| f.2);
    assert_eq!(length("long"), Some(MAX + 1), "{found:?}");
    assert_eq!(length("short"), Some(MAX), "{found:?}");
    assert_eq!(length("declared"), None, "{found:?}");
    // a function nested in another counts on its own
    let nested = format!("fn outer() {{\n{}}}\n", planted("inner", 98));
    let found = functions(&nested);
    assert_eq!(found.len(), 2, "{found:?}");
    assert_eq!(found[0].2, MAX + 3);
    assert_eq!(found[1], ("inner".to_string(), 2, MAX + 1));
}
