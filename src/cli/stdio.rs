//! `-` as a file name: standard input where a file is read, standard output where one is
//! written (the shell's convention, so that commands compose in pipes).

use anyhow::Context;
use std::io::Read;
use std::path::Path;

/// Whether `path` is `-`.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// How `path` is named in messages: `<stdin>` for `-`, else the path.
pub fn input_name(path: &Path) -> String {
    if is_stdio(path) {
        "<stdin>".into()
    } else {
        path.display().to_string()
    }
}

/// The text of `path`, or of standard input for `-`; errors name the file.
pub fn read_text(path: &Path) -> anyhow::Result<String> {
    if is_stdio(path) {
        let mut s = String::new();
        std::io::stdin()
            .lock()
            .read_to_string(&mut s)
            .context("<stdin>: cannot read")?;
        Ok(s)
    } else {
        std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))
    }
}

/// Refuses two inputs read from standard input in one command (`flags` names them).
pub fn one_stdin(paths: &[(&str, Option<&Path>)]) -> anyhow::Result<()> {
    let from_stdin: Vec<&str> = paths
        .iter()
        .filter(|(_, p)| p.is_some_and(is_stdio))
        .map(|(f, _)| *f)
        .collect();
    if from_stdin.len() > 1 {
        anyhow::bail!(
            "{} all read `-` (standard input); at most one input can come from standard input",
            from_stdin.join(", ")
        );
    }
    Ok(())
}
