//! The rigid bodies' names in QTM's 6D parameters (the XML of `GetParameters 6D`):
//! `<QTM_Parameters_Ver_1.xx><The_6D>…<Body><Name>Platform</Name>…</Body>…</The_6D>`, the
//! bodies in the order of the data packets' 6D component. Only what names the bodies is read
//! (each `<Body>`'s first `<Name>`), without allocating: a name is a slice of the XML that
//! unescapes itself when displayed.

use std::fmt;

use super::qtm::QtmError;

/// The `<Body>` elements of a 6D parameters document, in order.
#[derive(Clone, Debug)]
pub struct QtmBodyNames<'a> {
    rest: &'a str,
}

/// One body's name as it stands in the XML (entities not yet replaced); [`fmt::Display`]
/// writes it unescaped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QtmBodyName<'a> {
    /// The text between `<Name>` and `</Name>`, escaped.
    pub raw: &'a str,
}

/// The body names of `xml`, the reply to `GetParameters 6D`; refused without a `<The_6D>`
/// element. A `<Body>` with no `<Name>` has the empty name.
pub fn six_dof_body_names(xml: &str) -> Result<QtmBodyNames<'_>, QtmError> {
    let start = xml.find("<The_6D>").ok_or(QtmError::No6dParameters)?;
    let section = &xml[start + "<The_6D>".len()..];
    let end = section.find("</The_6D>").unwrap_or(section.len());
    Ok(QtmBodyNames { rest: &section[..end] })
}

/// The text between the first `open` and the next `close` of `text`, and what follows.
fn element<'a>(text: &'a str, open: &str, close: &str) -> Option<(&'a str, &'a str)> {
    let start = text.find(open)? + open.len();
    let inner = &text[start..];
    let end = inner.find(close)?;
    Some((&inner[..end], &inner[end + close.len()..]))
}

impl<'a> Iterator for QtmBodyNames<'a> {
    type Item = QtmBodyName<'a>;

    fn next(&mut self) -> Option<QtmBodyName<'a>> {
        // `<Body>` exactly: `<Bodies>` (the count) is another element.
        let (body, rest) = element(self.rest, "<Body>", "</Body>")?;
        self.rest = rest;
        let raw = element(body, "<Name>", "</Name>").map_or("", |(name, _)| name);
        Some(QtmBodyName { raw })
    }
}

impl fmt::Display for QtmBodyName<'_> {
    /// The name with XML's entities replaced (`&amp;` → `&`, `&#65;` → `A`); an entity it does
    /// not know is written as it stands.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut rest = self.raw;
        while let Some(at) = rest.find('&') {
            f.write_str(&rest[..at])?;
            let after = &rest[at..];
            let replaced = after.find(';').and_then(|end| entity(&after[1..end]).map(|c| (c, end + 1)));
            match replaced {
                Some((c, len)) => {
                    fmt::Write::write_char(f, c)?;
                    rest = &after[len..];
                }
                None => {
                    f.write_str("&")?;
                    rest = &after[1..];
                }
            }
        }
        f.write_str(rest)
    }
}

/// The character of entity `name` (between `&` and `;`).
fn entity(name: &str) -> Option<char> {
    match name {
        "amp" => Some('&'),
        "lt" => Some('<'),
        "gt" => Some('>'),
        "quot" => Some('"'),
        "apos" => Some('\''),
        _ => {
            let number = name.strip_prefix('#')?;
            let code = match number.strip_prefix('x') {
                Some(hex) => u32::from_str_radix(hex, 16).ok()?,
                None => number.parse().ok()?,
            };
            char::from_u32(code)
        }
    }
}
