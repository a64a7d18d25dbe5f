//! Where a field of a scene is written: a light walk over RON text that maps field paths
//! (`robots[1].params.mass_kg`, `events[0].at_s`, `plant.zones[2]`) to their line and column, so that
//! rules checked after parsing can point at the text as the parser's own errors do.
//!
//! Enum variants and tuple parentheses are transparent (`plant: Rapier(zones: ..)` gives
//! `plant.zones`); list elements are `[i]`. It reads text the parser has already accepted, so it
//! only has to be right about well-formed RON.

use std::collections::HashMap;

/// Field paths of a text and where each starts (1-based line and column, in characters).
#[derive(Debug, Default, Clone)]
pub struct Locations {
    at: HashMap<String, (usize, usize)>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Tok<'a> {
    Open(char),
    Close,
    Comma,
    Colon,
    Ident(&'a str),
    Other,
}

/// The tokens of `text` with their positions; comments, strings and whitespace are skipped or
/// folded into `Other`.
fn tokens(text: &str) -> Vec<(Tok<'_>, usize, usize)> {
    let mut out = Vec::new();
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let (mut i, mut line, mut col) = (0usize, 1usize, 1usize);
    let advance = |i: &mut usize, line: &mut usize, col: &mut usize| {
        if chars[*i].1 == '\n' {
            *line += 1;
            *col = 1;
        } else {
            *col += 1;
        }
        *i += 1;
    };
    while i < chars.len() {
        let (byte, c) = chars[i];
        let (l0, c0) = (line, col);
        match c {
            '/' if chars.get(i + 1).map(|x| x.1) == Some('/') => {
                while i < chars.len() && chars[i].1 != '\n' {
                    advance(&mut i, &mut line, &mut col);
                }
            }
            '/' if chars.get(i + 1).map(|x| x.1) == Some('*') => {
                let mut depth = 0usize;
                while i < chars.len() {
                    let (a, b) = (chars[i].1, chars.get(i + 1).map(|x| x.1));
                    if a == '/' && b == Some('*') {
                        depth += 1;
                        advance(&mut i, &mut line, &mut col);
                    } else if a == '*' && b == Some('/') {
                        depth -= 1;
                        advance(&mut i, &mut line, &mut col);
                        if depth == 0 {
                            advance(&mut i, &mut line, &mut col);
                            break;
                        }
                    }
                    advance(&mut i, &mut line, &mut col);
                }
            }
            '"' => {
                advance(&mut i, &mut line, &mut col);
                while i < chars.len() && chars[i].1 != '"' {
                    if chars[i].1 == '\\' {
                        advance(&mut i, &mut line, &mut col);
                    }
                    if i < chars.len() {
                        advance(&mut i, &mut line, &mut col);
                    }
                }
                if i < chars.len() {
                    advance(&mut i, &mut line, &mut col);
                }
                out.push((Tok::Other, l0, c0));
            }
            'r' if matches!(chars.get(i + 1).map(|x| x.1), Some('#' | '"')) => {
                // A raw string r#".."#, or a raw identifier r#name.
                let mut hashes = 0;
                advance(&mut i, &mut line, &mut col);
                while i < chars.len() && chars[i].1 == '#' {
                    hashes += 1;
                    advance(&mut i, &mut line, &mut col);
                }
                if i < chars.len() && chars[i].1 == '"' {
                    advance(&mut i, &mut line, &mut col);
                    'raw: while i < chars.len() {
                        if chars[i].1 == '"'
                            && (1..=hashes).all(|k| chars.get(i + k).map(|x| x.1) == Some('#'))
                        {
                            for _ in 0..=hashes {
                                advance(&mut i, &mut line, &mut col);
                            }
                            break 'raw;
                        }
                        advance(&mut i, &mut line, &mut col);
                    }
                    out.push((Tok::Other, l0, c0));
                } else {
                    let start = chars.get(i).map_or(text.len(), |x| x.0);
                    while i < chars.len() && (chars[i].1.is_alphanumeric() || chars[i].1 == '_') {
                        advance(&mut i, &mut line, &mut col);
                    }
                    let end = chars.get(i).map_or(text.len(), |x| x.0);
                    out.push((Tok::Ident(&text[start..end]), l0, c0));
                }
            }
            '\'' => {
                // A char literal: 'a' or '\n'.
                advance(&mut i, &mut line, &mut col);
                if i < chars.len() && chars[i].1 == '\\' {
                    advance(&mut i, &mut line, &mut col);
                }
                while i < chars.len() && chars[i].1 != '\'' {
                    advance(&mut i, &mut line, &mut col);
                }
                if i < chars.len() {
                    advance(&mut i, &mut line, &mut col);
                }
                out.push((Tok::Other, l0, c0));
            }
            '(' | '[' | '{' => {
                out.push((Tok::Open(c), l0, c0));
                advance(&mut i, &mut line, &mut col);
            }
            ')' | ']' | '}' => {
                out.push((Tok::Close, l0, c0));
                advance(&mut i, &mut line, &mut col);
            }
            ',' => {
                out.push((Tok::Comma, l0, c0));
                advance(&mut i, &mut line, &mut col);
            }
            ':' => {
                out.push((Tok::Colon, l0, c0));
                advance(&mut i, &mut line, &mut col);
            }
            c if c.is_whitespace() => advance(&mut i, &mut line, &mut col),
            c if c.is_alphabetic() || c == '_' => {
                while i < chars.len() && (chars[i].1.is_alphanumeric() || chars[i].1 == '_') {
                    advance(&mut i, &mut line, &mut col);
                }
                let end = chars.get(i).map_or(text.len(), |x| x.0);
                out.push((Tok::Ident(&text[byte..end]), l0, c0));
            }
            _ => {
                // Numbers and anything else: one token up to the next delimiter.
                while i < chars.len()
                    && !chars[i].1.is_whitespace()
                    && !matches!(
                        chars[i].1,
                        '(' | ')' | '[' | ']' | '{' | '}' | ',' | ':' | '"'
                    )
                {
                    advance(&mut i, &mut line, &mut col);
                }
                out.push((Tok::Other, l0, c0));
            }
        }
    }
    out
}

struct Frame {
    /// The path of the value this group belongs to.
    prefix: String,
    list: bool,
    index: usize,
    /// The field whose value is being read, in a struct.
    key: Option<String>,
    /// Whether the current list element has been recorded.
    element_seen: bool,
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

impl Locations {
    /// Walks `text` once.
    pub fn of(text: &str) -> Self {
        let toks = tokens(text);
        let mut at: HashMap<String, (usize, usize)> = HashMap::new();
        let mut stack: Vec<Frame> = Vec::new();
        let mut k = 0;
        while k < toks.len() {
            let (tok, line, col) = toks[k];
            // A new list element starts at its first token.
            if let Some(f) = stack.last_mut()
                && f.list
                && !f.element_seen
                && !matches!(tok, Tok::Close | Tok::Comma)
            {
                f.element_seen = true;
                at.entry(format!("{}[{}]", f.prefix, f.index))
                    .or_insert((line, col));
            }
            match tok {
                Tok::Ident(name)
                    if matches!(toks.get(k + 1), Some((Tok::Colon, _, _)))
                        && stack.last().is_some_and(|f| !f.list) =>
                {
                    if let Some(f) = stack.last_mut() {
                        let path = join(&f.prefix, name);
                        at.entry(path.clone()).or_insert((line, col));
                        f.key = Some(path);
                    }
                    k += 1; // the colon
                }
                Tok::Open(c) => {
                    if stack.is_empty() {
                        at.entry(String::new()).or_insert((line, col));
                    }
                    let prefix = match stack.last() {
                        None => String::new(),
                        Some(f) if f.list => format!("{}[{}]", f.prefix, f.index),
                        Some(f) => f.key.clone().unwrap_or_else(|| f.prefix.clone()),
                    };
                    stack.push(Frame {
                        prefix,
                        list: c == '[',
                        index: 0,
                        key: None,
                        element_seen: false,
                    });
                }
                Tok::Close => {
                    stack.pop();
                }
                Tok::Comma => {
                    if let Some(f) = stack.last_mut() {
                        if f.list {
                            if f.element_seen {
                                f.index += 1;
                            }
                            f.element_seen = false;
                        } else {
                            f.key = None;
                        }
                    }
                }
                _ => {}
            }
            k += 1;
        }
        Self { at }
    }

    /// Where `place` is written, or its nearest written ancestor (`robots[0].name` falls back to
    /// `robots[0]`), or the scene's opening parenthesis when none of them is written.
    pub fn find(&self, place: &str) -> Option<(usize, usize)> {
        let mut p = place;
        loop {
            if let Some(&pos) = self.at.get(p) {
                return Some(pos);
            }
            match p.rfind(['.', '[']) {
                Some(cut) => p = &p[..cut],
                None => return self.at.get("").copied(),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"Scene(
    duration_s: 1.0, // a comment: with a colon
    plant: Rapier(zones: [(min_m: (0.0, 0.0), max_m: (1.0, 1.0), mu: 0.1),
        (name: "b: [", min_m: (0.0, 0.0), max_m: (1.0, 1.0), mu: 0.1)]),
    robots: [
        (name: "a"),
        (params: (mass_kg: 3.0), reference: Pose((x: 1.0))),
    ],
    events: [ ( at_s: 2.0, action: SetMass(3.0) ) ],
)"#;

    #[test]
    fn fields_list_elements_and_nested_fields_are_found() {
        let l = Locations::of(TEXT);
        assert_eq!(l.find("duration_s"), Some((2, 5)));
        assert_eq!(l.find("plant.zones[0]"), Some((3, 27)));
        assert_eq!(l.find("plant.zones[1]"), Some((4, 9)));
        assert_eq!(l.find("plant.zones[1].mu"), Some((4, 62)));
        assert_eq!(l.find("robots[1].params.mass_kg"), Some((7, 19)));
        assert_eq!(l.find("robots[1].reference.x"), Some((7, 51)));
        assert_eq!(l.find("events[0].at_s"), Some((9, 17)));
    }

    #[test]
    fn a_field_left_out_falls_back_to_its_parent() {
        let l = Locations::of(TEXT);
        assert_eq!(l.find("robots[0].params"), Some((6, 9)));
        assert_eq!(l.find("control_rate_hz"), Some((1, 6)));
    }
}
