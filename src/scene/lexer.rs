//! Tokens of the pbrt-v3 scene language, each with its position.

use super::{Loc, SceneError};
pub use crate::params::NumText;

/// One token.
#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    /// A directive name or a bare word (`true`, `false`).
    Ident(String),
    /// A number, kept as written (parsed later to the precision it is used at).
    Num(NumText),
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
    let mut lexer = Lexer::new(src.to_string(), file);
    let mut out = Vec::new();
    while let Some(t) = lexer.next_token()? {
        out.push(t);
    }
    Ok(out)
}

/// Tokens one at a time, from text it owns: the parser holds one token at
/// a time, never the whole file's (a mesh of a million triangles is nine
/// million number tokens).
#[derive(Debug)]
pub struct Lexer {
    src: String,
    pos: usize,
    line: u32,
    col: u32,
    file: usize,
}

impl Lexer {
    /// The tokens of `src`, file index `file`; a leading byte-order mark is
    /// not part of the text.
    #[must_use]
    pub fn new(src: String, file: usize) -> Lexer {
        let pos = if src.starts_with('\u{feff}') { 3 } else { 0 };
        Lexer {
            src,
            pos,
            line: 1,
            col: 1,
            file,
        }
    }

    fn peek(&self) -> Option<char> {
        self.src[self.pos..].chars().next()
    }

    /// Takes one character; a line ends at LF, CR LF or a lone CR.
    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.pos += c.len_utf8();
        let lone_cr = c == '\r' && self.peek() != Some('\n');
        if c == '\n' || lone_cr {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    /// The next token, `None` at the end of the text.
    pub fn next_token(&mut self) -> Result<Option<Token>, SceneError> {
        loop {
            let Some(c) = self.peek() else {
                return Ok(None);
            };
            let loc = Loc {
                file: self.file,
                line: self.line,
                col: self.col,
            };
            if c.is_whitespace() {
                self.bump();
            } else if c == '#' {
                while let Some(c) = self.peek() {
                    if c == '\n' || c == '\r' {
                        break;
                    }
                    self.bump();
                }
            } else if c == '[' || c == ']' {
                self.bump();
                let tok = if c == '[' { Tok::Open } else { Tok::Close };
                return Ok(Some(Token { tok, loc }));
            } else if c == '"' {
                self.bump();
                let mut s = String::new();
                loop {
                    let Some(c) = self.bump() else {
                        return Err(SceneError::at(loc, "unterminated string"));
                    };
                    match c {
                        '\n' | '\r' => {
                            return Err(SceneError::at(
                                loc,
                                "unterminated string (newline inside quotes)",
                            ))
                        }
                        '"' => break,
                        '\\' => {
                            let Some(e) = self.bump() else {
                                return Err(SceneError::at(loc, "unterminated string"));
                            };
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
                return Ok(Some(Token {
                    tok: Tok::Str(s),
                    loc,
                }));
            } else if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' {
                let start = self.pos;
                while let Some(c) = self.peek() {
                    if c.is_ascii_alphanumeric() || c == '-' || c == '+' || c == '.' {
                        self.bump();
                    } else {
                        break;
                    }
                }
                let s = &self.src[start..self.pos];
                if !is_number(s) {
                    return Err(SceneError::at(loc, format!("malformed number '{s}'")));
                }
                return Ok(Some(Token {
                    tok: Tok::Num(NumText::new(s)),
                    loc,
                }));
            } else if c.is_ascii_alphabetic() || c == '_' {
                let start = self.pos;
                while let Some(c) = self.peek() {
                    if c.is_ascii_alphanumeric() || c == '_' {
                        self.bump();
                    } else {
                        break;
                    }
                }
                return Ok(Some(Token {
                    tok: Tok::Ident(self.src[start..self.pos].to_string()),
                    loc,
                }));
            } else {
                // escaped, so that a NUL or a byte-order mark is visible
                return Err(SceneError::at(
                    loc,
                    format!("unexpected character '{}'", c.escape_debug()),
                ));
            }
        }
    }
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
        assert_eq!(t[4].tok, Tok::Num(NumText::new("2.5e-1")));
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
