//! A forgiving lexical view of a `.scn` text, for the requests that must work while the text
//! is being typed (and so often does not parse): tokens, the blocks enclosing an offset, the
//! labels a file defines and the files it imports.
//!
//! It never decides what is valid: that is the dsl's load. It only says what the cursor is on.

/// What a token is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tok {
    /// A name: letters, digits and `_`, not starting with a digit.
    Ident,
    /// A number as written.
    Number,
    /// The unit after a number (`m/s`, `kWh`, `%`, `/min`), or the word after a count
    /// (`steps`).
    Unit,
    /// A string literal, quotes included (possibly unterminated).
    Str,
    /// A line break.
    Newline,
    /// Any other character (`{`, `}`, `=`, `;`, `(`, ...).
    Punct(char),
}

/// One token and its byte range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Token {
    /// What it is.
    pub(crate) kind: Tok,
    /// First byte.
    pub(crate) start: usize,
    /// One past the last byte.
    pub(crate) end: usize,
}

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

fn is_unit_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '^' | '/' | '%')
}

/// The tokens of `text`; comments and spaces are dropped. Never fails.
pub(crate) fn tokens(text: &str) -> Vec<Token> {
    let mut out: Vec<Token> = Vec::new();
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        let take_while = |chars: &mut std::iter::Peekable<std::str::CharIndices<'_>>,
                          f: &dyn Fn(char) -> bool| {
            let mut end = i + c.len_utf8();
            while let Some(&(j, d)) = chars.peek() {
                if !f(d) {
                    break;
                }
                end = j + d.len_utf8();
                chars.next();
            }
            end
        };
        let after_number = out.last().is_some_and(|t| t.kind == Tok::Number);
        let kind;
        let end;
        match c {
            '\n' => {
                kind = Tok::Newline;
                end = i + 1;
            }
            '#' => {
                take_while(&mut chars, &|d| d != '\n');
                continue;
            }
            c if c.is_whitespace() => continue,
            '"' => {
                let mut e = i + 1;
                let mut escaped = false;
                while let Some(&(j, d)) = chars.peek() {
                    if d == '\n' {
                        break;
                    }
                    chars.next();
                    e = j + d.len_utf8();
                    if escaped {
                        escaped = false;
                    } else if d == '\\' {
                        escaped = true;
                    } else if d == '"' {
                        break;
                    }
                }
                kind = Tok::Str;
                end = e;
            }
            c if after_number && (c.is_ascii_alphabetic() || c == '%' || c == '/') => {
                kind = Tok::Unit;
                end = take_while(&mut chars, &is_unit_char);
            }
            c if c.is_ascii_digit()
                || ((c == '-' || c == '+')
                    && chars.peek().is_some_and(|&(_, d)| d.is_ascii_digit())) =>
            {
                let mut e = i + c.len_utf8();
                let mut prev = c;
                while let Some(&(j, d)) = chars.peek() {
                    let rest = &text[j..];
                    let fine = d.is_ascii_digit()
                        || d == '_'
                        || (d == '.' && !rest.starts_with(".."))
                        || ((d == 'e' || d == 'E')
                            && rest[1..].starts_with(|x: char| x.is_ascii_digit() || x == '-'))
                        || ((d == '-' || d == '+') && (prev == 'e' || prev == 'E'));
                    if !fine {
                        break;
                    }
                    chars.next();
                    e = j + d.len_utf8();
                    prev = d;
                }
                kind = Tok::Number;
                end = e;
            }
            c if c.is_alphabetic() || c == '_' => {
                kind = Tok::Ident;
                end = take_while(&mut chars, &is_ident_char);
            }
            c => {
                kind = Tok::Punct(c);
                end = i + c.len_utf8();
            }
        }
        out.push(Token {
            kind,
            start: i,
            end,
        });
    }
    out
}

/// Where a token stands in its statement.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    /// The first word of a statement: a key, a block kind, a definition kind or a keyword.
    Head,
    /// The word after a block or definition kind (`aircraft quad {`, `sector west = ...`).
    Label,
    /// A word after the statement's `=` (a value, or a name inside a call).
    Value {
        /// The statement's first word (the key, or the kind of a definition).
        key: String,
    },
    /// The unit after a number in a value.
    Unit {
        /// The statement's first word.
        key: String,
    },
    /// A word of a `require` condition (a built-in check or a field path).
    Require,
    /// The string of an `import` statement.
    Import,
    /// Anything else (a `require` condition, a `param` name, punctuation).
    Other,
}

/// What an offset is on: the enclosing blocks, and the token and its role.
#[derive(Clone, Debug)]
pub(crate) struct Context<'t> {
    /// The kinds of the enclosing blocks, outermost first.
    pub(crate) blocks: Vec<String>,
    /// The token under or just before the offset (a word being typed), if any.
    pub(crate) token: Option<Token>,
    /// Its text (`""` without a token, or for a new word).
    pub(crate) word: &'t str,
    /// Its role.
    pub(crate) role: Role,
}

/// The context of `offset` in `text`. A word ending exactly at `offset` counts as under it
/// (the word being completed); at a statement's start with no word, the role is
/// [`Role::Head`] with an empty word.
pub(crate) fn context(text: &str, offset: usize) -> Context<'_> {
    let toks = tokens(text);
    let mut blocks: Vec<String> = Vec::new();
    // Tokens of the statement being read, since its start.
    let mut stmt: Vec<Token> = Vec::new();
    let mut token = None;
    for t in &toks {
        if t.start >= offset && !(t.start == offset && is_word(t.kind)) {
            break;
        }
        if t.end >= offset && is_word(t.kind) && t.start <= offset {
            token = Some(*t);
            break;
        }
        match t.kind {
            Tok::Newline | Tok::Punct(';') => stmt.clear(),
            Tok::Punct('{') => {
                let head = stmt
                    .first()
                    .filter(|h| h.kind == Tok::Ident)
                    .map(|h| text[h.start..h.end].to_string())
                    .unwrap_or_default();
                blocks.push(head);
                stmt.clear();
            }
            Tok::Punct('}') => {
                blocks.pop();
                stmt.clear();
            }
            _ => stmt.push(*t),
        }
    }
    let word = token.map_or("", |t| &text[t.start..t.end]);
    let head_text = |h: &Token| text[h.start..h.end].to_string();
    let role = match (token, stmt.first()) {
        (Some(t), _) if t.kind == Tok::Str => match stmt.first() {
            Some(h) if &text[h.start..h.end] == "import" => Role::Import,
            _ => Role::Other,
        },
        (_, None) => Role::Head,
        (t, Some(h)) => {
            let key = head_text(h);
            let has_eq = stmt.iter().any(|s| s.kind == Tok::Punct('='));
            let is_unit = t.is_some_and(|t| t.kind == Tok::Unit)
                || (t.is_none() && stmt.last().is_some_and(|l| l.kind == Tok::Number));
            if key == "require" && blocks.is_empty() {
                Role::Require
            } else if matches!(key.as_str(), "import" | "param" | "require" | "sweep") {
                Role::Other
            } else if has_eq && is_unit {
                Role::Unit { key }
            } else if has_eq {
                Role::Value { key }
            } else if stmt.len() == 1 && h.kind == Tok::Ident {
                Role::Label
            } else {
                Role::Other
            }
        }
    };
    Context {
        blocks,
        token,
        word,
        role,
    }
}

fn is_word(kind: Tok) -> bool {
    matches!(kind, Tok::Ident | Tok::Unit | Tok::Str | Tok::Number)
}

/// A label a file defines: a sector, a no-fly zone, a customer, an aircraft, a fleet group, a
/// customer group, or a parameter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Label {
    /// The kind that defines it (`sector`, `no_fly`, `customer`, `aircraft`, `group`,
    /// `generate`, `param`).
    pub(crate) kind: String,
    /// The name.
    pub(crate) name: String,
    /// Where the name is written (bytes).
    pub(crate) start: usize,
    /// One past its end.
    pub(crate) end: usize,
}

/// The kinds whose second word is a label.
pub(crate) const LABEL_KINDS: &[&str] = &[
    "sector", "no_fly", "customer", "aircraft", "group", "generate", "param",
];

/// The labels `text` defines, in order.
pub(crate) fn labels(text: &str) -> Vec<Label> {
    let toks = tokens(text);
    let mut out = Vec::new();
    let mut at_start = true;
    for (i, t) in toks.iter().enumerate() {
        if at_start && t.kind == Tok::Ident {
            let kind = &text[t.start..t.end];
            if let Some(next) = toks.get(i + 1).filter(|n| n.kind == Tok::Ident) {
                if LABEL_KINDS.contains(&kind) {
                    out.push(Label {
                        kind: kind.to_string(),
                        name: text[next.start..next.end].to_string(),
                        start: next.start,
                        end: next.end,
                    });
                }
            }
        }
        at_start = matches!(
            t.kind,
            Tok::Newline | Tok::Punct(';') | Tok::Punct('{') | Tok::Punct('}')
        );
    }
    out
}

/// An `import "path"` statement: the path as written and the string's byte range.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Import {
    /// The path between the quotes (escapes `\"` and `\\` undone).
    pub(crate) path: String,
    /// The string's first byte.
    pub(crate) start: usize,
    /// One past its end.
    pub(crate) end: usize,
}

/// The top-level imports of `text`, in order.
pub(crate) fn imports(text: &str) -> Vec<Import> {
    let toks = tokens(text);
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut at_start = true;
    for (i, t) in toks.iter().enumerate() {
        match t.kind {
            Tok::Punct('{') => depth += 1,
            Tok::Punct('}') => depth = depth.saturating_sub(1),
            _ => {}
        }
        if at_start && depth == 0 && t.kind == Tok::Ident && &text[t.start..t.end] == "import" {
            if let Some(s) = toks.get(i + 1).filter(|n| n.kind == Tok::Str) {
                let raw = &text[s.start..s.end];
                let inner = raw
                    .strip_prefix('"')
                    .map(|r| r.strip_suffix('"').unwrap_or(r))
                    .unwrap_or(raw);
                out.push(Import {
                    path: inner.replace("\\\"", "\"").replace("\\\\", "\\"),
                    start: s.start,
                    end: s.end,
                });
            }
        }
        at_start = matches!(
            t.kind,
            Tok::Newline | Tok::Punct(';') | Tok::Punct('{') | Tok::Punct('}')
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<(Tok, &str)> {
        tokens(text)
            .into_iter()
            .map(|t| (t.kind, &text[t.start..t.end]))
            .collect()
    }

    #[test]
    fn numbers_units_ranges_and_strings() {
        assert_eq!(
            kinds("speed = 54 km/h # fast\nseeds = 1..10; s = \"a \\\" b\""),
            vec![
                (Tok::Ident, "speed"),
                (Tok::Punct('='), "="),
                (Tok::Number, "54"),
                (Tok::Unit, "km/h"),
                (Tok::Newline, "\n"),
                (Tok::Ident, "seeds"),
                (Tok::Punct('='), "="),
                (Tok::Number, "1"),
                (Tok::Punct('.'), "."),
                (Tok::Punct('.'), "."),
                (Tok::Number, "10"),
                (Tok::Punct(';'), ";"),
                (Tok::Ident, "s"),
                (Tok::Punct('='), "="),
                (Tok::Str, "\"a \\\" b\""),
            ]
        );
        assert_eq!(kinds("r = 2 /min")[3], (Tok::Unit, "/min"));
        assert_eq!(kinds("x = -1.5e-3 %")[2], (Tok::Number, "-1.5e-3"));
    }

    #[test]
    fn context_finds_blocks_and_roles() {
        let text = "aircraft quad {\n    battery {\n        reserve = 25 %\n    }\n    cru\n}\n";
        let at = |needle: &str| text.find(needle).unwrap() + needle.len();
        let c = context(text, at("reserve"));
        assert_eq!(c.blocks, ["aircraft", "battery"]);
        assert_eq!((c.word, c.role), ("reserve", Role::Head));
        let c = context(text, at("25 %"));
        assert_eq!(
            c.role,
            Role::Unit {
                key: "reserve".into()
            }
        );
        let c = context(text, at("cru"));
        assert_eq!(c.blocks, ["aircraft"]);
        assert_eq!((c.word, c.role), ("cru", Role::Head));
        let c = context(text, at("aircraft q"));
        assert_eq!((c.word, c.role), ("quad", Role::Label));
        let c = context("require rea", 11);
        assert_eq!((c.word, c.role), ("rea", Role::Require));
        let c = context("fleet {\n    aircraft = \n}", 23);
        assert_eq!(
            (c.word, c.role),
            (
                "",
                Role::Value {
                    key: "aircraft".into()
                }
            )
        );
    }

    #[test]
    fn labels_and_imports() {
        let text = "import \"common/a.scn\"\nparam n = 3\nworld {\n    sector west = compass(west)\n    no_fly tower = circle((0 m, 0 m), 5 m)\n}\naircraft quad { preset = derived }\n";
        let names: Vec<(String, String)> =
            labels(text).into_iter().map(|l| (l.kind, l.name)).collect();
        assert_eq!(
            names,
            [
                ("param", "n"),
                ("sector", "west"),
                ("no_fly", "tower"),
                ("aircraft", "quad")
            ]
            .map(|(a, b)| (a.to_string(), b.to_string()))
        );
        let i = imports(text);
        assert_eq!(i.len(), 1);
        assert_eq!(i[0].path, "common/a.scn");
        assert_eq!(&text[i[0].start..i[0].end], "\"common/a.scn\"");
    }

    #[test]
    fn never_panics_on_odd_text() {
        for text in [
            "\"",
            "1e",
            "-",
            "}}}{",
            "é = 1 é",
            "x = 1 \u{1d11e}",
            "import \"",
            "1..",
            "#",
        ] {
            for i in 0..=text.len() + 1 {
                let _ = context(text, i);
            }
            let _ = labels(text);
            let _ = imports(text);
        }
    }
}
