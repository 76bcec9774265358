//! Tokens of the pbrt-v3 scene language, each with its position.

use super::{Loc, SceneError};

/// One token.
#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    /// A directive name or a bare word (`true`, `false`).
    Ident(String),
    /// A number, kept as written (parsed later to the precision it is used at).
    Num(String),
    /// A quoted string, escapes resolved.
    Str(String),
    /// `[`
    Open,
    /// `]`
    Close,
}

/// A token and where it starts.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    /// The token.
    pub tok: Tok,
    /// Its position.
    pub loc: Loc,
}

/// Splits `src` into tokens; `#` starts a comment that runs to the end of the
/// line. `file` is the index of the file for locations.
pub fn lex(src: &str, file: usize) -> Result<Vec<Token>, SceneError> {
    let mut out = Vec::new();
    // a leading byte-order mark is not part of the text
    let mut it = src
        .strip_prefix('\u{feff}')
        .unwrap_or(src)
        .chars()
        .peekable();
    let (mut line, mut col) = (1u32, 1u32);
    // a line ends at LF, CR LF or a lone CR (old Mac files)
    macro_rules! bump {
        ($c:expr) => {{
            let lone_cr = $c == '\r' && it.peek() != Some(&'\n');
            if $c == '\n' || lone_cr {
                line += 1;
                col = 1;
            } else {
                col += 1;
            }
        }};
    }
    while let Some(&c) = it.peek() {
        let loc = Loc { file, line, col };
        if c.is_whitespace() {
            it.next();
            bump!(c);
        } else if c == '#' {
            while let Some(&c) = it.peek() {
                if c == '\n' || c == '\r' {
                    break;
                }
                it.next();
                bump!(c);
            }
        } else if c == '[' || c == ']' {
            it.next();
            bump!(c);
            out.push(Token {
                tok: if c == '[' { Tok::Open } else { Tok::Close },
                loc,
            });
        } else if c == '"' {
            it.next();
            bump!(c);
            let mut s = String::new();
            loop {
                let Some(c) = it.next() else {
                    return Err(SceneError::at(loc, "unterminated string"));
                };
                if c == '\n' || c == '\r' {
                    return Err(SceneError::at(
                        loc,
                        "unterminated string (newline inside quotes)",
                    ));
                }
                bump!(c);
                match c {
                    '"' => break,
                    '\\' => {
                        let Some(e) = it.next() else {
                            return Err(SceneError::at(loc, "unterminated string"));
                        };
                        bump!(e);
                        s.push(match e {
                            'n' => '\n',
                            't' => '\t',
                            'r' => '\r',
                            'b' => '\u{8}',
                            'f' => '\u{c}',
                            other => other,
                        });
                    }
                    c => s.push(c),
                }
            }
            out.push(Token {
                tok: Tok::Str(s),
                loc,
            });
        } else if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' {
            let mut s = String::new();
            while let Some(&c) = it.peek() {
                if c.is_ascii_alphanumeric() || c == '-' || c == '+' || c == '.' {
                    s.push(c);
                    it.next();
                    bump!(c);
                } else {
                    break;
                }
            }
            if !is_number(&s) {
                return Err(SceneError::at(loc, format!("malformed number '{s}'")));
            }
            out.push(Token {
                tok: Tok::Num(s),
                loc,
            });
        } else if c.is_ascii_alphabetic() || c == '_' {
            let mut s = String::new();
            while let Some(&c) = it.peek() {
                if c.is_ascii_alphanumeric() || c == '_' {
                    s.push(c);
                    it.next();
                    bump!(c);
                } else {
                    break;
                }
            }
            out.push(Token {
                tok: Tok::Ident(s),
                loc,
            });
        } else {
            // escaped, so that a NUL or a byte-order mark is visible
            return Err(SceneError::at(
                loc,
                format!("unexpected character '{}'", c.escape_debug()),
            ));
        }
    }
    Ok(out)
}

/// `[+-]? (digits [. digits?] | . digits) ([eE] [+-]? digits)?`
fn is_number(s: &str) -> bool {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let start = i;
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
    }
    let mut digits = i > start;
    if i < b.len() && b[i] == b'.' {
        i += 1;
        let f = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        digits |= i > f;
    }
    if !digits {
        return false;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        i += 1;
        if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
            i += 1;
        }
        let e = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        if i == e {
            return false;
        }
    }
    i == b.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_and_positions() {
        let t = lex("Shape \"sphere\" # c\n  \"float radius\" [ 2.5e-1 ]", 0).unwrap();
        assert_eq!(t[0].tok, Tok::Ident("Shape".into()));
        assert_eq!(t[1].tok, Tok::Str("sphere".into()));
        assert_eq!((t[2].loc.line, t[2].loc.col), (2, 3));
        assert_eq!(t[4].tok, Tok::Num("2.5e-1".into()));
    }

    #[test]
    fn bad_tokens_are_located() {
        let e = lex("Shape \"sph", 0).unwrap_err();
        assert_eq!((e.loc.unwrap().line, e.loc.unwrap().col), (1, 7));
        let e = lex("\n  1.2.3", 0).unwrap_err();
        assert_eq!((e.loc.unwrap().line, e.loc.unwrap().col), (2, 3));
        assert!(lex("@", 0).is_err());
        assert!(
            is_number("-.5")
                && is_number("5.")
                && is_number("1e9")
                && !is_number("1e")
                && !is_number("-")
        );
    }
}
