//! HTML for the self-contained report page (`report.html`): text escaping, the subset of
//! Markdown that `report.md` uses turned into HTML (headings, paragraphs, lists, tables, fenced
//! code, `**bold**`, `*emphasis*`, `` `code` ``), base64 for `data:` URIs, and the page
//! frame (inline CSS and the inline figure check; nothing is loaded from anywhere).
//!
//! Every piece of text is escaped before any markup is added, so user input (tire names, file
//! names, the command line) always renders as text.

use std::fmt::Write as _;

/// `s` with `&`, `<`, `>`, `"` and `'` replaced by entities: safe as element text and inside a
/// quoted attribute.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 (RFC 4648, with padding) of `bytes`.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Replaces pairs of `marker` in already-escaped text by `<tag>…</tag>` (left alone if the
/// markers are unpaired).
fn pairs(text: &str, marker: &str, tag: &str) -> String {
    let parts: Vec<&str> = text.split(marker).collect();
    if parts.len() < 3 || parts.len().is_multiple_of(2) {
        return text.to_string();
    }
    let mut out = String::new();
    for (i, p) in parts.iter().enumerate() {
        if i > 0 {
            let _ = write!(out, "<{}{tag}>", if i % 2 == 1 { "" } else { "/" });
        }
        out.push_str(p);
    }
    out
}

/// First of the private-use characters that stand for backslash-escaped ASCII punctuation
/// while [`inline`] looks for markup (U+E000 + the character's code).
const ESCAPED_BASE: u32 = 0xE000;

/// One line of Markdown text as HTML: escaped, `` `code` `` spans, then `**bold**` and
/// `*emphasis*` outside code. A backslash escape (`\*`, `\<`, `\|`, `\\`, ... any ASCII
/// punctuation, as CommonMark and `report::md_cell` write them) is that character as text:
/// it opens no code span, emphasis or tag.
pub fn inline(md: &str) -> String {
    let mut held = String::with_capacity(md.len());
    let mut chars = md.chars().peekable();
    while let Some(c) = chars.next() {
        match chars.peek() {
            Some(&n) if c == '\\' && n.is_ascii_punctuation() => {
                chars.next();
                held.extend(char::from_u32(ESCAPED_BASE + n as u32));
            }
            _ => held.push(c),
        }
    }
    let mut out = String::new();
    for (i, part) in held.split('`').enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<code>{}</code>", escape(part));
        } else {
            out.push_str(&pairs(&pairs(&escape(part), "**", "strong"), "*", "em"));
        }
    }
    out.chars()
        .map(|c| match u32::from(c).checked_sub(ESCAPED_BASE) {
            Some(k) if k < 128 => escape(&char::from(k as u8).to_string()),
            _ => c.to_string(),
        })
        .collect()
}

/// The cells of a Markdown table row (`| a | b |`); `\|` inside a cell is kept as text.
fn cells(row: &str) -> Vec<String> {
    let row = row.trim();
    let row = row.strip_prefix('|').unwrap_or(row);
    let row = row.strip_suffix('|').unwrap_or(row);
    let mut out = vec![String::new()];
    let mut chars = row.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            // A backslash escape (`\|`, `\\`, ...) stays in its cell as it is, for `inline`.
            '\\' if chars.peek().is_some_and(char::is_ascii_punctuation) => {
                let cell = out.last_mut().expect("a cell");
                cell.push('\\');
                cell.extend(chars.next());
            }
            '|' => out.push(String::new()),
            c => out.last_mut().expect("a cell").push(c),
        }
    }
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

/// A table cell as HTML: a cell with a validity mark (⚠) or a `flagged` verdict (not a
/// header named "flagged …") gets `class="flag"`.
fn td(tag: &str, cell: &str) -> String {
    let class = if cell.contains('⚠') || (tag == "td" && cell.starts_with("flagged")) {
        " class=\"flag\""
    } else {
        ""
    };
    format!("<{tag}{class}>{}</{tag}>", inline(cell))
}

/// The Markdown subset of `report.md` as HTML: `#`…`####` headings (with `id`s from
/// `slug`), paragraphs, `- ` lists, pipe tables (the second row is the `|---|` rule), fenced
/// code blocks (` ``` `) and the inline forms of [`inline`].
pub fn markdown(md: &str) -> String {
    let mut out = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    let mut para: Vec<&str> = Vec::new();
    let flush = |para: &mut Vec<&str>, out: &mut String| {
        if !para.is_empty() {
            let _ = writeln!(out, "<p>{}</p>", inline(&para.join(" ")));
            para.clear();
        }
    };
    while i < lines.len() {
        let line = lines[i];
        let t = line.trim_start();
        if t.starts_with("```") {
            flush(&mut para, &mut out);
            let mut code = Vec::new();
            i += 1;
            while i < lines.len() && !lines[i].trim_start().starts_with("```") {
                code.push(lines[i]);
                i += 1;
            }
            let _ = writeln!(out, "<pre><code>{}</code></pre>", escape(&code.join("\n")));
            i += 1;
            continue;
        }
        let level = t.chars().take_while(|&c| c == '#').count();
        if (1..=4).contains(&level) && t[level..].starts_with(' ') {
            flush(&mut para, &mut out);
            let text = t[level..].trim();
            let _ = writeln!(
                out,
                "<h{level} id=\"{}\">{}</h{level}>",
                slug(text),
                inline(text)
            );
            i += 1;
            continue;
        }
        if t.starts_with('|') {
            flush(&mut para, &mut out);
            let _ = writeln!(out, "<div class=\"table\"><table>");
            let header = cells(t);
            let _ = writeln!(
                out,
                "<thead><tr>{}</tr></thead><tbody>",
                header.iter().map(|c| td("th", c)).collect::<String>()
            );
            i += 1;
            if i < lines.len() && lines[i].trim_start().starts_with("|-") {
                i += 1;
            }
            while i < lines.len() && lines[i].trim_start().starts_with('|') {
                let _ = writeln!(
                    out,
                    "<tr>{}</tr>",
                    cells(lines[i])
                        .iter()
                        .map(|c| td("td", c))
                        .collect::<String>()
                );
                i += 1;
            }
            let _ = writeln!(out, "</tbody></table></div>");
            continue;
        }
        if let Some(item) = t.strip_prefix("- ") {
            flush(&mut para, &mut out);
            let _ = writeln!(out, "<ul>");
            let _ = writeln!(out, "<li>{}</li>", inline(item));
            i += 1;
            while i < lines.len() {
                let next = lines[i].trim_start();
                if let Some(item) = next.strip_prefix("- ") {
                    let _ = writeln!(out, "<li>{}</li>", inline(item));
                    i += 1;
                } else {
                    break;
                }
            }
            let _ = writeln!(out, "</ul>");
            continue;
        }
        if t.is_empty() {
            flush(&mut para, &mut out);
        } else {
            para.push(t);
        }
        i += 1;
    }
    flush(&mut para, &mut out);
    out
}

/// A heading's anchor: lower-case ASCII letters and digits, runs of anything else as `-`.
pub fn slug(text: &str) -> String {
    let mut s = String::new();
    for c in text.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    s.trim_matches('-').to_string()
}

/// The inline style sheet of the page.
const CSS: &str = "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}\
h1,h2,h3{line-height:1.2}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}\
div.table{overflow-x:auto}table{border-collapse:collapse;margin:1em 0;font-size:.9em}\
th,td{border:1px solid #bbb;padding:.25em .5em;text-align:left;vertical-align:top}thead th{background:#eee}\
td.flag,th.flag,span.flag{background:#fff3cd;color:#7a4d00}\
code,pre{font-family:ui-monospace,monospace;font-size:.9em}pre{background:#f5f5f5;padding:.6em;overflow-x:auto;white-space:pre-wrap}\
figure{margin:1.5em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}figcaption{font-size:.9em;color:#444}\
.legend{border:1px solid #ccc;padding:.5em 1em;background:#fafafa}";

/// The inline script that checks the figures once the page has loaded: for every `img` its
/// natural size and laid-out box, written as JSON into `<pre id="figure-check">` (tests read
/// it from the DOM a headless browser dumps).
const FIGURE_CHECK: &str = "window.addEventListener('load',function(){var r=[];\
document.querySelectorAll('figure img').forEach(function(i){var b=i.getBoundingClientRect();\
r.push({id:i.id,complete:i.complete,natural_width:i.naturalWidth,natural_height:i.naturalHeight,width:b.width,height:b.height});});\
var p=document.getElementById('figure-check');p.textContent=JSON.stringify(r);p.setAttribute('data-figures',String(r.length));});";

/// The whole page: `title` (escaped) and `body` (HTML), with the inline style sheet, the figure
/// check and an empty `<pre id="figure-check" hidden>` for it.
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n{body}\n\
         <pre id=\"figure-check\" hidden></pre>\n<script>{FIGURE_CHECK}</script>\n</body>\n</html>\n",
        escape(title)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup_and_quotes() {
        assert_eq!(
            escape("<script>\"a&b\"'"),
            "&lt;script&gt;&quot;a&amp;b&quot;&#39;"
        );
        // Markdown inline forms do not unescape anything.
        assert_eq!(
            inline("`<b>` **x<y>**"),
            "<code>&lt;b&gt;</code> <strong>x&lt;y&gt;</strong>"
        );
    }

    #[test]
    fn escaped_user_text_renders_as_itself() {
        // What report.md writes for a user's name is, through this page's Markdown, the name as
        // text: no tag, code span or emphasis opened by it.
        for name in [
            "<script>alert(1)</script>",
            "<img src=x onerror=alert(1)>",
            "</style><!-- x -->",
            "a`<b>`c",
            "**bold** _u_ ~~s~~ [l](javascript:x) ![i](y)",
            "back\\slash\\",
            "p|i|pe",
            "&lt; &amp;",
            "Größe 225/45 R17 (0.25 MPa)",
        ] {
            assert_eq!(
                inline(&crate::report::md_cell(name)),
                escape(name),
                "{name}"
            );
            let code = crate::report::md_code(name);
            let html = inline(&code);
            assert!(
                !html.contains('<') || html.starts_with("<code>"),
                "{name}: {html}"
            );
            assert!(html.contains(&escape(name)), "{name}: {html}");
        }
        // The private-use characters this page's reader uses do not turn into markup.
        let private = "a\u{E03C}b\u{E000}";
        assert_eq!(
            inline(&crate::report::md_cell(private)),
            "a\\u{e03c}b\\u{e000}"
        );
        // The same inside a table cell.
        let row = format!("| {} | x |", crate::report::md_cell("a|b\\"));
        assert_eq!(cells(&row), ["a\\|b\\\\", "x"]);
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }

    #[test]
    fn tables_lists_headings_and_flags() {
        let html = markdown(
            "# T\n\nsome *text*\nmore\n\n| a | flagged cells |\n|---|---|\n| 1 \\| 2 | x ⚠ airborne |\n| flagged (τ 1) | 3 |\n\n- one\n- two\n\n```\n<x> & y\n```\n",
        );
        assert!(html.contains("<h1 id=\"t\">T</h1>"), "{html}");
        assert!(html.contains("<p>some <em>text</em> more</p>"), "{html}");
        assert!(
            html.contains("<td>1 | 2</td><td class=\"flag\">x ⚠ airborne</td>"),
            "{html}"
        );
        assert!(html.contains("<li>one</li>\n<li>two</li>"), "{html}");
        assert!(
            html.contains("<pre><code>&lt;x&gt; &amp; y</code></pre>"),
            "{html}"
        );
        assert!(html.contains("<th>flagged cells</th>"), "{html}");
        assert!(
            html.contains("<td class=\"flag\">flagged (τ 1)</td>"),
            "{html}"
        );
        assert_eq!(html.matches("<tr>").count(), 3);
    }
}
