//! Finds where a field path (`obstacles[1].shape.radius_m`) is written in RON text, so a
//! semantic error can point at `file:line:col` like a syntax error does.

#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Vec<Seg> {
    let mut segs = Vec::new();
    for part in path.split('.') {
        let mut rest = part;
        if let Some(i) = rest.find('[') {
            if i > 0 {
                segs.push(Seg::Key(rest[..i].to_string()));
            }
            rest = &rest[i..];
            while let Some(stripped) = rest.strip_prefix('[') {
                let end = stripped.find(']').unwrap_or(stripped.len());
                segs.push(Seg::Index(stripped[..end].parse().unwrap_or(usize::MAX)));
                rest = stripped.get(end + 1..).unwrap_or("");
            }
        } else if !rest.is_empty() {
            segs.push(Seg::Key(rest.to_string()));
        }
    }
    segs
}

enum Frame {
    Struct { key: Option<String> },
    List { index: usize },
}

fn current_path(stack: &[Frame]) -> Vec<Seg> {
    stack
        .iter()
        .filter_map(|f| match f {
            Frame::Struct { key } => key.clone().map(Seg::Key),
            Frame::List { index } => Some(Seg::Index(*index)),
        })
        .collect()
}

/// 1-based (line, column) of the field named by `path`, or of its longest written prefix
/// when the field itself is absent (a default applies); `None` if nothing matches.
pub fn locate(src: &str, path: &str) -> Option<(usize, usize)> {
    let target = parse_path(path);
    let chars: Vec<char> = src.chars().collect();
    let mut stack: Vec<Frame> = Vec::new();
    let mut best: Option<(usize, (usize, usize))> = None;
    let (mut line, mut col) = (1usize, 1usize);
    let mut i = 0;
    let advance = |c: char, line: &mut usize, col: &mut usize| {
        if c == '\n' {
            *line += 1;
            *col = 1;
        } else {
            *col += 1;
        }
    };
    let consider = |stack: &[Frame], pos: (usize, usize), best: &mut Option<(usize, (usize, usize))>| {
        let cur = current_path(stack);
        if cur.len() <= target.len() && target[..cur.len()] == cur[..] && best.is_none_or(|(n, _)| cur.len() > n) {
            *best = Some((cur.len(), pos));
        }
        cur == target
    };
    let mut list_value_pending = false;
    while i < chars.len() {
        let c = chars[i];
        // Comments and strings carry no structure.
        if c == '/' && chars.get(i + 1) == Some(&'/') {
            while i < chars.len() && chars[i] != '\n' {
                advance(chars[i], &mut line, &mut col);
                i += 1;
            }
            continue;
        }
        if c == '/' && chars.get(i + 1) == Some(&'*') {
            while i < chars.len() && !(chars[i] == '*' && chars.get(i + 1) == Some(&'/')) {
                advance(chars[i], &mut line, &mut col);
                i += 1;
            }
            for _ in 0..2 {
                if i < chars.len() {
                    advance(chars[i], &mut line, &mut col);
                    i += 1;
                }
            }
            continue;
        }
        if list_value_pending && !c.is_whitespace() && c != ']' {
            list_value_pending = false;
            if consider(&stack, (line, col), &mut best) {
                return Some((line, col));
            }
        }
        if c == '"' {
            advance(c, &mut line, &mut col);
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                if chars[i] == '\\' {
                    advance(chars[i], &mut line, &mut col);
                    i += 1;
                }
                if i < chars.len() {
                    advance(chars[i], &mut line, &mut col);
                    i += 1;
                }
            }
        } else if c.is_alphabetic() || c == '_' {
            let (start_line, start_col) = (line, col);
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_' || chars[i] == '#') {
                advance(chars[i], &mut line, &mut col);
                i += 1;
            }
            let ident: String = chars[start..i].iter().collect();
            let mut j = i;
            while j < chars.len() && chars[j].is_whitespace() {
                j += 1;
            }
            let is_key = chars.get(j) == Some(&':') && chars.get(j + 1) != Some(&':');
            if is_key && let Some(Frame::Struct { key }) = stack.last_mut() {
                *key = Some(ident.trim_start_matches("r#").to_string());
                if consider(&stack, (start_line, start_col), &mut best) {
                    return Some((start_line, start_col));
                }
            }
            continue;
        } else {
            match c {
                '(' | '{' => stack.push(Frame::Struct { key: None }),
                '[' => {
                    stack.push(Frame::List { index: 0 });
                    list_value_pending = true;
                }
                ')' | '}' | ']' => {
                    stack.pop();
                }
                ',' => match stack.last_mut() {
                    Some(Frame::List { index }) => {
                        *index += 1;
                        list_value_pending = true;
                    }
                    Some(Frame::Struct { key }) => *key = None,
                    None => {}
                },
                _ => {}
            }
        }
        if i < chars.len() {
            advance(chars[i], &mut line, &mut col);
            i += 1;
        }
    }
    best.filter(|(n, _)| *n > 0).map(|(_, pos)| pos)
}

#[cfg(test)]
mod tests {
    use super::locate;

    const SRC: &str = "Scenario(\n  name: \"x\", // a comment: with colon\n  swarm: (\n    cruise_speed_m_s: -1.0,\n  ),\n  obstacles: [\n    (shape: Circle(radius_m: 3.0)),\n    (shape: Circle(radius_m: -2.0), at: (x: 1, y: 2)),\n  ],\n)\n";

    #[test]
    fn finds_nested_field() {
        assert_eq!(locate(SRC, "swarm.cruise_speed_m_s"), Some((4, 5)));
    }

    #[test]
    fn finds_field_in_second_list_element() {
        assert_eq!(locate(SRC, "obstacles[1].shape.radius_m"), Some((8, 20)));
        assert_eq!(locate(SRC, "obstacles[1].at.y"), Some((8, 48)));
    }

    #[test]
    fn absent_field_falls_back_to_parent() {
        assert_eq!(locate(SRC, "swarm.safe_distance_m"), Some((3, 3)));
        assert_eq!(locate(SRC, "obstacles[1]"), Some((8, 5)));
        assert_eq!(locate(SRC, "seed"), None);
    }
}
