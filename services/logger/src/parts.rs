//! The numbered files of one match's log.
//!
//! A log is cut into parts of at most `[logger] max_file_mb` (a camera log grows by
//! about 14 GB an hour, more than many file systems and tools take in one file). The
//! first part is `<name>.sslog`, the next ones `<name>-part2.sslog`, `<name>-part3.sslog`
//! and so on, in the same directory; each part is a complete log with its own file
//! header. `inspect`, `export` and `replay` take any part and read the whole set in
//! order.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};

/// The extension of logs.
pub const EXTENSION: &str = "sslog";

/// What marks a part after the first.
const PART: &str = "-part";

/// The name of a log without its part number and extension, and its part number
/// (1 for the first).
pub fn part_of(path: &Path) -> Option<(String, u32)> {
    let name = path.file_name()?.to_str()?;
    let stem = name.strip_suffix(&format!(".{EXTENSION}"))?;
    if let Some((base, number)) = stem.rsplit_once(PART)
        && let Ok(n) = number.parse::<u32>()
        && n >= 2
        && number.bytes().all(|b| b.is_ascii_digit())
    {
        return Some((base.to_owned(), n));
    }
    Some((stem.to_owned(), 1))
}

/// Part `n` of the log whose first part is named `base` in `dir`.
pub fn part_path(dir: &Path, base: &str, n: u32) -> PathBuf {
    match n {
        0 | 1 => dir.join(format!("{base}.{EXTENSION}")),
        n => dir.join(format!("{base}{PART}{n}.{EXTENSION}")),
    }
}

/// Every part of the log `path` belongs to, in order. A file whose name is not a
/// log's (an exported league log, say) is a set of its own.
pub fn log_set(path: &Path) -> Result<Vec<PathBuf>> {
    if !path.exists() {
        bail!("no log at {}", path.display());
    }
    let Some((base, _)) = part_of(path) else {
        return Ok(vec![path.to_owned()]);
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut parts: Vec<(u32, PathBuf)> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|entry| entry.ok().map(|entry| entry.path()))
        .filter_map(|p| match part_of(&p) {
            Some((b, n)) if b == base => Some((n, p)),
            _ => None,
        })
        .collect();
    parts.sort();
    Ok(parts.into_iter().map(|(_, p)| p).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_numbered_after_the_first() {
        let dir = Path::new("/logs");
        assert_eq!(
            part_path(dir, "ssl-20261218-101500", 1),
            Path::new("/logs/ssl-20261218-101500.sslog")
        );
        let third = part_path(dir, "ssl-20261218-101500", 3);
        assert_eq!(third, Path::new("/logs/ssl-20261218-101500-part3.sslog"));
        assert_eq!(part_of(&third), Some(("ssl-20261218-101500".into(), 3)));
        // A name clash suffix (`-1`) is part of the name, not a part number.
        assert_eq!(
            part_of(Path::new("/logs/ssl-20261218-101500-1.sslog")),
            Some(("ssl-20261218-101500-1".into(), 1))
        );
        assert_eq!(
            part_of(Path::new("x-part+2.sslog")),
            Some(("x-part+2".into(), 1))
        );
        assert_eq!(part_of(Path::new("match.log.gz")), None);
    }

    #[test]
    fn a_set_is_every_part_in_order_from_any_part() {
        let dir = tempfile::tempdir().expect("dir");
        for name in [
            "m-part10.sslog",
            "m.sslog",
            "m-part2.sslog",
            "other.sslog",
            "m-1.sslog",
        ] {
            std::fs::write(dir.path().join(name), b"").expect("file");
        }
        let expected: Vec<PathBuf> = ["m.sslog", "m-part2.sslog", "m-part10.sslog"]
            .iter()
            .map(|n| dir.path().join(n))
            .collect();
        assert_eq!(
            log_set(&dir.path().join("m-part2.sslog")).expect("set"),
            expected
        );
        assert_eq!(log_set(&dir.path().join("m.sslog")).expect("set"), expected);
        assert_eq!(
            log_set(&dir.path().join("other.sslog")).expect("set"),
            vec![dir.path().join("other.sslog")]
        );
        let error = log_set(&dir.path().join("none.sslog")).expect_err("missing");
        assert!(error.to_string().contains("none.sslog"), "{error}");
    }
}
