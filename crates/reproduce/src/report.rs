//! A small document model written out twice: `report.md` (figures linked) and a
//! self-contained `report.html` (figures embedded as base64 PNG, no network access).

use std::fmt::Write as _;

use crate::tables::TextTable;

/// One block of the report.
#[derive(Debug, Clone)]
pub enum Block {
    /// A heading of level 1-3.
    Heading(u8, String),
    /// A paragraph (plain text; `code` spans in backticks).
    Para(String),
    /// A bulleted list.
    List(Vec<String>),
    /// A table.
    Table(TextTable),
    /// A figure: relative path of the PNG (and its SVG beside it), title, caption, PNG bytes.
    Figure {
        /// Path of the PNG relative to the report.
        png: String,
        /// Title.
        title: String,
        /// Caption.
        caption: String,
        /// The PNG file's bytes (embedded in the HTML).
        bytes: Vec<u8>,
    },
}

/// The whole report.
#[derive(Debug, Clone, Default)]
pub struct Doc {
    /// Blocks in order.
    pub blocks: Vec<Block>,
}

impl Doc {
    /// Appends a heading.
    pub fn h(&mut self, level: u8, text: impl Into<String>) {
        self.blocks.push(Block::Heading(level, text.into()));
    }
    /// Appends a paragraph.
    pub fn p(&mut self, text: impl Into<String>) {
        self.blocks.push(Block::Para(text.into()));
    }
    /// Appends a list.
    pub fn list(&mut self, items: Vec<String>) {
        self.blocks.push(Block::List(items));
    }
    /// Appends a table.
    pub fn table(&mut self, t: TextTable) {
        self.blocks.push(Block::Table(t));
    }

    /// Markdown text.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        for b in &self.blocks {
            match b {
                Block::Heading(l, t) => {
                    let _ = writeln!(s, "{} {t}\n", "#".repeat(*l as usize));
                }
                Block::Para(t) => {
                    let _ = writeln!(s, "{t}\n");
                }
                Block::List(items) => {
                    for i in items {
                        let _ = writeln!(s, "- {i}");
                    }
                    s.push('\n');
                }
                Block::Table(t) => {
                    let esc = |c: &str| c.replace('|', "\\|");
                    let _ = writeln!(
                        s,
                        "| {} |",
                        t.header
                            .iter()
                            .map(|c| esc(c))
                            .collect::<Vec<_>>()
                            .join(" | ")
                    );
                    let _ = writeln!(s, "|{}", "---|".repeat(t.header.len()));
                    for r in &t.rows {
                        let _ = writeln!(
                            s,
                            "| {} |",
                            r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
                        );
                    }
                    s.push('\n');
                }
                Block::Figure {
                    png,
                    title,
                    caption,
                    ..
                } => {
                    let svg = png.trim_end_matches(".png").to_string() + ".svg";
                    let _ = writeln!(
                        s,
                        "![{title}]({png})\n\n*{title}.* {caption} ([SVG]({svg}))\n"
                    );
                }
            }
        }
        s
    }

    /// Self-contained HTML: inline CSS, figures as data URIs, and a load-time check that
    /// writes into `#render-check` how many figures rendered and which errors occurred (read
    /// by the headless-browser test).
    pub fn html(&self, title: &str) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<script>{CHECK}</script>\n<style>{CSS}</style>\n</head>\n<body>\n<main>\n",
            esc(title)
        );
        for b in &self.blocks {
            match b {
                Block::Heading(l, t) => {
                    let id: String = t
                        .to_lowercase()
                        .chars()
                        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
                        .collect();
                    let _ = writeln!(s, "<h{l} id=\"{id}\">{}</h{l}>", inline(t));
                }
                Block::Para(t) => {
                    let _ = writeln!(s, "<p>{}</p>", inline(t));
                }
                Block::List(items) => {
                    s.push_str("<ul>\n");
                    for i in items {
                        let _ = writeln!(s, "<li>{}</li>", inline(i));
                    }
                    s.push_str("</ul>\n");
                }
                Block::Table(t) => {
                    s.push_str("<div class=\"table\"><table>\n<thead><tr>");
                    for h in &t.header {
                        let _ = write!(s, "<th>{}</th>", esc(h));
                    }
                    s.push_str("</tr></thead>\n<tbody>\n");
                    for r in &t.rows {
                        s.push_str("<tr>");
                        for c in r {
                            let _ = write!(s, "<td>{}</td>", esc(c));
                        }
                        s.push_str("</tr>\n");
                    }
                    s.push_str("</tbody></table></div>\n");
                }
                Block::Figure {
                    title,
                    caption,
                    bytes,
                    ..
                } => {
                    let _ = writeln!(
                        s,
                        "<figure><img class=\"figure\" alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption><b>{}.</b> {}</figcaption></figure>",
                        esc(title),
                        base64(bytes),
                        esc(title),
                        inline(caption)
                    );
                }
            }
        }
        s.push_str("<pre id=\"render-check\" hidden></pre>\n</main>\n</body>\n</html>\n");
        s
    }
}

const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:0;background:#fafafa;color:#222}main{max-width:1060px;margin:0 auto;padding:24px 32px;background:#fff}h1{font-size:1.7em}h2{border-bottom:1px solid #ddd;padding-bottom:4px;margin-top:2em}table{border-collapse:collapse;font-size:0.9em;margin:8px 0}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}th{background:#f0f0f0}div.table{overflow-x:auto}figure{margin:16px 0}figure img{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:0.9em;color:#444}code{background:#f3f3f3;padding:0 3px}";

/// Records script errors and failed resources from the start, and after `load` writes
/// `figures=N rendered=M errors=K` into `#render-check`.
const CHECK: &str = "(function(){var errors=[];window.addEventListener('error',function(e){var t=e.target;errors.push(t&&t.tagName?('failed to load '+t.tagName):String(e.message))},true);var ce=console.error;console.error=function(){errors.push(Array.prototype.join.call(arguments,' '));return ce.apply(console,arguments)};window.addEventListener('load',function(){var imgs=document.querySelectorAll('img.figure');var ok=0;for(var i=0;i<imgs.length;i++){var r=imgs[i].getBoundingClientRect();if(imgs[i].complete&&imgs[i].naturalWidth>0&&r.width>0&&r.height>0){ok++}}var el=document.getElementById('render-check');el.textContent='figures='+imgs.length+' rendered='+ok+' errors='+errors.length+(errors.length?' '+errors.join(' | '):'');el.setAttribute('data-done','1')})})();";

/// HTML-escapes text.
pub fn esc(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Escapes text and turns `code` spans into `<code>`.
fn inline(t: &str) -> String {
    let mut out = String::new();
    for (i, part) in esc(t).split('`').enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<code>{part}</code>");
        } else {
            out.push_str(part);
        }
    }
    out
}

/// Standard base64 (RFC 4648) with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn html_escapes_and_embeds() {
        let mut d = Doc::default();
        d.h(1, "A <b> & c");
        d.p("use `ppc run`");
        d.blocks.push(Block::Figure {
            png: "f.png".into(),
            title: "T".into(),
            caption: "c".into(),
            bytes: b"foo".to_vec(),
        });
        let h = d.html("x");
        assert!(
            h.contains("A &lt;b&gt; &amp; c")
                && h.contains("<code>ppc run</code>")
                && h.contains("data:image/png;base64,Zm9v")
        );
        let m = d.markdown();
        assert!(m.contains("![T](f.png)") && m.contains("f.svg"));
    }
}
