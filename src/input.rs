//! Reading input files with bounds: every reader (scene files, `Include`,
//! PLY meshes, rays) reads through here, so that no file, however large or
//! endless (`/dev/zero`), makes the process allocate without limit.
//!
//! Text is read in chunks; a line longer than [`MAX_LINE_BYTES`] or a file
//! larger than [`MAX_FILE_BYTES`] is an error the moment it is seen, naming
//! the line. Text that is not UTF-8 is an error at the line and column of the
//! first bad byte. Line endings are LF, CR LF or a lone CR; a leading UTF-8
//! byte-order mark is dropped.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// The largest file any reader takes (1 GiB).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// The longest line a text reader takes (64 MiB; pbrt files put whole
/// meshes on one line: the killeroo's longest is 232 kB).
pub const MAX_LINE_BYTES: usize = 64 << 20;

/// A file that could not be read, or read within the bounds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputError {
    /// The 1-based line the problem is on, when it has one.
    pub line: Option<usize>,
    /// The 1-based column (in characters), when it has one.
    pub col: Option<usize>,
    /// What is wrong.
    pub msg: String,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.col) {
            (Some(l), Some(c)) => write!(f, "{l}:{c}: {}", self.msg),
            (Some(l), None) => write!(f, "{l}: {}", self.msg),
            _ => f.write_str(&self.msg),
        }
    }
}

impl std::error::Error for InputError {}

fn plain(msg: String) -> InputError {
    InputError {
        line: None,
        col: None,
        msg,
    }
}

/// The error for a line past `limit` that starts after the text `before`:
/// its line number counted there (LF, CR LF or a lone CR end a line).
fn too_long(before: &[u8], limit: usize) -> InputError {
    let mut line = 1;
    let mut prev = 0u8;
    for &b in before {
        if b == b'\r' || (b == b'\n' && prev != b'\r') {
            line += 1;
        }
        prev = b;
    }
    InputError {
        line: Some(line),
        col: None,
        msg: format!(
            "the line is longer than {} MiB (the limit on one line)",
            limit >> 20
        ),
    }
}

/// Reads at most `max` bytes of `path`, and lines of at most `max_line`
/// bytes when `max_line` is given; the bytes.
fn read_bounded(path: &Path, max: u64, max_line: Option<usize>) -> Result<Vec<u8>, InputError> {
    read_with(path, max, max_line, 0, |_| Ok(()))
}

/// [`read_bounded`], with `check` called on the first `first` bytes (or
/// the whole file, if shorter) before the rest is read: a file whose start
/// is wrong is refused without reading on.
fn read_with(
    path: &Path,
    max: u64,
    max_line: Option<usize>,
    first: usize,
    check: impl FnOnce(&[u8]) -> Result<(), String>,
) -> Result<Vec<u8>, InputError> {
    let mut check = Some(check);
    let f = std::fs::File::open(path).map_err(|e| plain(e.to_string()))?;
    let mut r = f.take(max + 1);
    let mut out = Vec::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut run = 0usize;
    loop {
        let n = r.read(&mut buf).map_err(|e| plain(e.to_string()))?;
        if n == 0 {
            break;
        }
        if out.len() < first && out.len() + n >= first {
            let mut head = out.clone();
            head.extend_from_slice(&buf[..n]);
            if let Some(c) = check.take() {
                c(&head[..first]).map_err(plain)?;
            }
        }
        if let Some(limit) = max_line {
            // only the line that runs on from the chunks before can be too
            // long (a chunk is far shorter than the limit): the bytes up to
            // this chunk's first line end, then the run after its last
            let chunk = &buf[..n];
            let is_end = |b: &u8| *b == b'\n' || *b == b'\r';
            match (
                chunk.iter().position(is_end),
                chunk.iter().rposition(is_end),
            ) {
                (Some(first), Some(last)) => {
                    if run + first > limit {
                        return Err(too_long(&out, limit));
                    }
                    run = n - last - 1;
                }
                _ => {
                    run += n;
                    if run > limit {
                        return Err(too_long(&out, limit));
                    }
                }
            }
        }
        out.extend_from_slice(&buf[..n]);
        if out.len() as u64 > max {
            return Err(plain(format!(
                "larger than {} MiB (the limit on one file)",
                max >> 20
            )));
        }
    }
    if let Some(c) = check.take() {
        c(&out).map_err(plain)?;
    }
    Ok(out)
}

/// The bytes of a binary file (a PLY mesh), at most [`MAX_FILE_BYTES`];
/// `check` sees the first `first` bytes (or the whole file, if shorter)
/// before the rest is read, and refuses the file with its error.
pub fn read_bytes(
    path: &Path,
    first: usize,
    check: impl FnOnce(&[u8]) -> Result<(), String>,
) -> Result<Vec<u8>, InputError> {
    read_with(path, MAX_FILE_BYTES, None, first, check)
}

/// The text of `path`: at most [`MAX_FILE_BYTES`], lines of at most
/// [`MAX_LINE_BYTES`], UTF-8, with a leading byte-order mark dropped and
/// every line ending (CR LF, lone CR) turned into LF.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    let bytes = read_bounded(path, MAX_FILE_BYTES, Some(MAX_LINE_BYTES))?;
    text_of(bytes)
}

/// [`read_text`]'s decoding of bytes already read.
pub fn text_of(bytes: Vec<u8>) -> Result<String, InputError> {
    match String::from_utf8(bytes) {
        Ok(s) => Ok(normalize(s)),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let bytes = e.into_bytes();
            let good = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
            let (line, col) = position(good);
            Err(InputError {
                line: Some(line),
                col: Some(col),
                msg: format!("not UTF-8 text (the byte 0x{:02x})", bytes[at]),
            })
        }
    }
}

/// The 1-based line and column just after `text`, lines ending at LF, CR LF
/// or a lone CR.
fn position(text: &str) -> (usize, usize) {
    let (mut line, mut col) = (1, 1);
    let mut prev = '\0';
    for c in text.chars() {
        if c == '\n' && prev == '\r' {
            // the CR already ended the line
        } else if c == '\n' || c == '\r' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
        prev = c;
    }
    (line, col)
}

/// A leading byte-order mark dropped, CR LF and lone CR turned into LF.
#[must_use]
pub fn normalize(s: String) -> String {
    let s = match s.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => s,
    };
    if !s.contains('\r') {
        return s;
    }
    s.replace("\r\n", "\n").replace('\r', "\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("ulpray-input-{}-{name}", std::process::id()));
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn bounds_positions_and_line_endings() {
        // an endless file stops at the line limit, without reading it all
        let e = read_text(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.line, Some(1));
        assert!(e.msg.contains("longer than 64 MiB"), "{e}");
        // a bad byte at line 3, column 4 (lone CR, then CR LF line ends)
        let p = file("bad", b"ab\rcd\r\nxyz\xffw");
        let e = read_text(&p).unwrap_err();
        assert_eq!(e.to_string(), "3:4: not UTF-8 text (the byte 0xff)");
        let p = file("ok", b"\xef\xbb\xbfa\rb\r\nc\n");
        assert_eq!(read_text(&p).unwrap(), "a\nb\nc\n");
        assert!(read_bytes(Path::new("/nonexistent/x"), 0, |_| Ok(())).is_err());
        // the check on the start refuses an endless file after its first bytes
        let e = read_bytes(Path::new("/dev/zero"), 1 << 20, |b| {
            if b.len() == 1 << 20 {
                Err("no header".into())
            } else {
                Ok(())
            }
        })
        .unwrap_err();
        assert_eq!(e.msg, "no header");
    }

    #[test]
    fn a_file_past_the_limit_is_refused() {
        let p = file("big", &vec![b'x'; 1000]);
        let e = read_bounded(&p, 999, None).unwrap_err();
        assert!(e.msg.contains("larger than"), "{e}");
        assert_eq!(read_bounded(&p, 1000, None).unwrap().len(), 1000);
        let e = read_bounded(&p, 5000, Some(100)).unwrap_err();
        assert_eq!(e.line, Some(1));
    }
}
