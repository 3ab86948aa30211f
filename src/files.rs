//! Reading input files that a user names: only regular files (a FIFO or a device such as
//! `/dev/urandom` would block or never end), and only up to a size the caller states.

use std::io::{Error, ErrorKind, Read};
use std::path::Path;

/// The bytes of the regular file at `path`, refused when it holds more than `limit` bytes.
pub fn read_regular(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    if !std::fs::metadata(path)?.is_file() {
        return Err(Error::new(ErrorKind::InvalidInput, "not a regular file"));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)?.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(Error::new(ErrorKind::InvalidData, format!("larger than {} MiB", limit >> 20)));
    }
    Ok(bytes)
}

/// The UTF-8 text of the regular file at `path` (see [`read_regular`]), without a leading
/// byte-order mark.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    let text = String::from_utf8(read_regular(path, limit)?).map_err(|e| {
        Error::new(ErrorKind::InvalidData, format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()))
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}
