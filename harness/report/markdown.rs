//! Escaping text from results for Markdown, as `report::html` does for HTML: a model name, a
//! note, a task id or a path becomes text, never a link, an image, emphasis, a code span's end,
//! raw HTML or a table cell's end, whatever it holds.

/// `s` as Markdown text (in a paragraph, a list item or a table cell): every character that
/// could start markup (links and images `[ ] !`, emphasis `* _ ~`, code `` ` ``, raw HTML and
/// autolinks `< >`, entities `&`, escapes `\`, cells `|`) backslash-escaped, which CommonMark and
/// GitHub read as the character itself; line breaks become spaces.
pub fn md_text(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' | '`' | '*' | '_' | '[' | ']' | '!' | '<' | '>' | '&' | '|' | '~' => {
                out.push('\\');
                out.push(c);
            }
            '\n' | '\r' => out.push(' '),
            _ => out.push(c),
        }
    }
    out
}

/// `s` as a Markdown code span, outside a table: fenced by one backtick more than the longest run
/// of backticks in it, padded with a space where it starts or ends with a backtick or a space (a
/// code span shows its content literally, so nothing else needs escaping).
pub fn md_code(s: &str) -> String {
    let s = s.replace(['\n', '\r'], " ");
    let mut longest = 0;
    let mut run = 0;
    for c in s.chars() {
        run = if c == '`' { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    let fence = "`".repeat(longest + 1);
    let pad = if s.starts_with(['`', ' ']) || s.ends_with(['`', ' ']) { " " } else { "" };
    format!("{fence}{pad}{s}{pad}{fence}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markup_in_text_is_escaped() {
        assert_eq!(md_text("a|b\nc"), "a\\|b c");
        assert_eq!(md_text("[x](javascript:alert(1))"), "\\[x\\](javascript:alert(1))");
        assert_eq!(md_text("![i](http://e/x.png)"), "\\!\\[i\\](http://e/x.png)");
        assert_eq!(md_text("<script>alert(1)</script>"), "\\<script\\>alert(1)\\</script\\>");
        assert_eq!(md_text("*a* _b_ ~~c~~ `d` &lt; \\"), "\\*a\\* \\_b\\_ \\~\\~c\\~\\~ \\`d\\` \\&lt; \\\\");
        assert_eq!(md_text("python:m.py:M"), "python:m.py:M");
    }

    #[test]
    fn a_code_span_cannot_be_closed_from_inside() {
        assert_eq!(md_code("oracle"), "`oracle`");
        assert_eq!(md_code("a`b"), "``a`b``");
        assert_eq!(md_code("`x``"), "``` `x`` ```");
        assert_eq!(md_code("a\nb"), "`a b`");
    }
}
