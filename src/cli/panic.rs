//! What a panic (a bug: no input should reach one) shows the user: one line
//! that asks for a report, and the distinct exit status [`STATUS`], instead of
//! Rust's message and backtrace hint.

/// The exit status of a panic (`EX_SOFTWARE` of `sysexits.h`).
pub const STATUS: i32 = 70;

/// The one line a panic with `message` at `location` prints.
pub fn line(message: &str, location: Option<&std::panic::Location>) -> String {
    let at = location.map_or(String::new(), |l| format!(" at {}:{}", l.file(), l.line()));
    let message = message.lines().next().unwrap_or("");
    format!(
        "pellicle: internal error ({message}{at}); this is a bug: please report it with the command and its input files"
    )
}

/// Installs the panic hook: the [`line`] on stderr, then exit with [`STATUS`]
/// (from whichever thread panicked).
pub fn install() {
    std::panic::set_hook(Box::new(|info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        eprintln!("{}", line(&message, info.location()));
        std::process::exit(STATUS);
    }));
}
