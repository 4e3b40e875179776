//! Making ron's parse errors say what a scenario author needs: which field, and what was
//! expected there, in words.

use ron::error::Error;

/// The name of the last `field:` written before `line:col` (1-based), skipping comments and
/// strings: the field whose value a between-fields error (`Expected comma`) interrupted.
pub fn field_before(src: &str, line: usize, col: usize) -> Option<String> {
    let upto = offset(src, line, col).min(src.len());
    let text = strip_comments_and_strings(&src[..upto]);
    let bytes = text.as_bytes();
    let mut k = bytes.len();
    while k > 0 {
        k -= 1;
        if bytes[k] != b':' || bytes.get(k + 1) == Some(&b':') || (k > 0 && bytes[k - 1] == b':') {
            continue;
        }
        let mut end = k;
        while end > 0 && bytes[end - 1].is_ascii_whitespace() {
            end -= 1;
        }
        let mut start = end;
        while start > 0 && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_') {
            start -= 1;
        }
        if start < end && !bytes[start].is_ascii_digit() {
            return Some(text[start..end].to_string());
        }
    }
    None
}

/// Whether an error is raised between two fields (after a value), so the path serde tracked is
/// the enclosing struct's, and the field is the one just written.
pub fn between_fields(code: &Error) -> bool {
    matches!(code, Error::ExpectedComma | Error::ExpectedStructLikeEnd | Error::ExpectedArrayEnd | Error::ExpectedMapEnd | Error::TrailingCharacters)
}

/// Whether the text at `line:col` goes on like a value (a letter, digit, `.` or quote), so an
/// error there belongs to the value just read.
pub fn continues_value(src: &str, line: usize, col: usize) -> bool {
    src[offset(src, line, col).min(src.len())..].chars().next().is_some_and(|c| c.is_alphanumeric() || c == '.' || c == '"' || c == '_')
}

/// ron's message, in words that say what the field needs where ron's own are terse.
pub fn explain(code: &Error, src: &str, line: usize, col: usize) -> String {
    let mut start = offset(src, line, col).min(src.len());
    // ron points past a minus sign.
    if start > 0 && src.as_bytes()[start - 1] == b'-' {
        start -= 1;
    }
    let at = &src[start..];
    match code {
        Error::ExpectedComma if at.starts_with('.') || at.starts_with('e') || at.starts_with('E') => {
            "expected a whole number, found a fraction (this field counts, e.g. 10)".into()
        }
        Error::ExpectedInteger => format!("expected a whole number, found {}", token(at)),
        Error::ExpectedFloat => format!("expected a number, found {}", token(at)),
        Error::ExpectedBoolean => format!("expected true or false, found {}", token(at)),
        Error::ExpectedString => format!("expected a \"quoted string\", found {}", token(at)),
        Error::IntegerOutOfBounds => format!("{} is out of range: this field takes a whole number from 0 up", token(at)),
        other => other.to_string(),
    }
}

/// The first identifier of a RON document (its top-level struct name, e.g. `Scenario`, `Sweep`).
pub fn first_identifier(src: &str) -> Option<&str> {
    let body = src.lines().map(|l| l.split("//").next().unwrap_or("")).find(|l| !l.trim().is_empty())?;
    let start = src.find(body.trim_start())?;
    let rest = &src[start..];
    let end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len());
    (end > 0).then(|| &rest[..end])
}

/// The value written at the start of `at`, quoted for a message.
fn token(at: &str) -> String {
    let at = at.trim_start();
    let end = if let Some(rest) = at.strip_prefix('"') {
        rest.find('"').map_or(at.len(), |k| k + 2)
    } else {
        at.find(|c: char| c == ',' || c == ')' || c == ']' || c.is_whitespace()).unwrap_or(at.len())
    };
    let t = &at[..end.min(at.len())];
    if t.is_empty() { "nothing".into() } else { format!("`{}`", t.chars().take(40).collect::<String>()) }
}

/// The byte offset of 1-based `line:col` (columns count characters).
fn offset(src: &str, line: usize, col: usize) -> usize {
    let mut start = 0;
    for (k, l) in src.split_inclusive('\n').enumerate() {
        if k + 1 == line {
            return start + l.char_indices().nth(col.saturating_sub(1)).map_or(l.len(), |(b, _)| b);
        }
        start += l.len();
    }
    src.len()
}

/// `text` with `//` comments and string contents blanked (lengths kept).
fn strip_comments_and_strings(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let (mut in_string, mut in_comment, mut escaped) = (false, false, false);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if in_comment {
            if c == '\n' {
                in_comment = false;
                out.push('\n');
            } else {
                out.push(' ');
            }
        } else if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            out.push(if c == '"' { '"' } else { ' ' });
            for _ in 1..c.len_utf8() {
                out.push(' ');
            }
        } else if c == '/' && chars.peek() == Some(&'/') {
            in_comment = true;
            out.push(' ');
        } else {
            if c == '"' {
                in_string = true;
            }
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_field_before_an_error_skips_comments_and_strings() {
        let src = "Scenario(\n  name: \"a: b\", // note: here\n  ticks_per_second: 10.5,\n)";
        assert_eq!(field_before(src, 3, 23).as_deref(), Some("ticks_per_second"));
        assert_eq!(field_before(src, 2, 9).as_deref(), Some("name"));
        assert_eq!(field_before("(", 1, 1), None);
    }

    #[test]
    fn the_first_identifier_is_the_document_struct() {
        assert_eq!(first_identifier("// c\n\n  Sweep(\n name: \"x\")"), Some("Sweep"));
        assert_eq!(first_identifier("(seed: 1)"), None);
        assert_eq!(first_identifier(""), None);
    }

    #[test]
    fn messages_name_what_was_written() {
        assert_eq!(explain(&Error::ExpectedInteger, "agents: \"three\",", 1, 9), "expected a whole number, found `\"three\"`");
        assert_eq!(explain(&Error::IntegerOutOfBounds, "seed: -5,", 1, 7), "`-5` is out of range: this field takes a whole number from 0 up");
    }
}
