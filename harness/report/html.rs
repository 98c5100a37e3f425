//! Escaping text from results for HTML and SVG, which every page and figure does to all of it.

/// Escapes the five characters that matter in HTML (and SVG) text and attribute values.
pub fn html_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// A relative file path as the path of a URL: every byte but letters, digits, `-._~` and `/`
/// percent-encoded, so no part of it can read as a scheme (`javascript:`), a query, a fragment or
/// the end of an attribute or a Markdown link, and a browser opens the file it names.
pub fn url_path(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    for b in path.bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'/' => out.push(char::from(b)),
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_cannot_become_a_scheme_or_leave_its_link() {
        assert_eq!(url_path("../r/videos/drawer-close-t0.gif"), "../r/videos/drawer-close-t0.gif");
        assert_eq!(url_path("javascript:alert(1)"), "javascript%3Aalert%281%29");
        assert_eq!(url_path("a b\"><x>#?é"), "a%20b%22%3E%3Cx%3E%23%3F%C3%A9");
    }

    #[test]
    fn text_from_results_is_escaped() {
        assert_eq!(
            html_escape("<script>alert('x')</script> & \"y\""),
            "&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; &quot;y&quot;"
        );
    }
}
