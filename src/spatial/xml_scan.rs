//! A minimal scan of the start tags of an XML text: their names and
//! attributes, skipping comments, CDATA, processing instructions and
//! declarations. It reads only what `urdf-rs` does not report by element: the
//! `type` of every `<joint>` (so that an unknown type is refused naming its
//! joint) and the urvm `<buoyancy>` extension. The XML itself is validated by
//! `urdf-rs`; on text it cannot follow, the scan stops early.

/// One start (or empty-element) tag.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tag {
    /// Element name.
    pub name: String,
    /// Attributes in document order, entity references decoded.
    pub attrs: Vec<(String, String)>,
}

impl Tag {
    /// The value of attribute `name`.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

fn decode(v: &str) -> String {
    v.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Every start tag of `xml` named `name`, in document order.
pub(crate) fn tags_named(xml: &str, name: &str) -> Vec<Tag> {
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        let skip_to = |s: &str, end: &str| s.find(end).map(|k| k + end.len());
        let next = if rest.starts_with("<!--") {
            skip_to(rest, "-->")
        } else if rest.starts_with("<![CDATA[") {
            skip_to(rest, "]]>")
        } else if rest.starts_with("<?") {
            skip_to(rest, "?>")
        } else if rest.starts_with("<!") || rest.starts_with("</") {
            skip_to(rest, ">")
        } else {
            match parse_tag(&rest[1..]) {
                Some((tag, used)) => {
                    if tag.name == name {
                        out.push(tag);
                    }
                    Some(1 + used)
                }
                None => None,
            }
        };
        match next {
            Some(k) => rest = &rest[k..],
            None => break,
        }
    }
    out
}

/// Parse `name attr="v" ...>` (after the `<`); returns the tag and the bytes used.
fn parse_tag(s: &str) -> Option<(Tag, usize)> {
    let is_end = |c: char| c.is_whitespace() || c == '/' || c == '>';
    let name_len = s.find(is_end)?;
    let mut tag = Tag {
        name: s[..name_len].to_string(),
        attrs: Vec::new(),
    };
    let mut i = name_len;
    loop {
        let t = &s[i..];
        let ws = t.len() - t.trim_start().len();
        i += ws;
        let t = &s[i..];
        if t.starts_with("/>") {
            return Some((tag, i + 2));
        }
        if t.starts_with('>') {
            return Some((tag, i + 1));
        }
        let eq = t.find('=')?;
        let key = t[..eq].trim();
        if key.is_empty() || key.contains(|c: char| c.is_whitespace() || c == '>' || c == '<') {
            return None;
        }
        let after = &t[eq + 1..];
        let lead = after.len() - after.trim_start().len();
        let after = &after[lead..];
        let quote = after.chars().next().filter(|c| *c == '"' || *c == '\'')?;
        let close = after[1..].find(quote)?;
        tag.attrs
            .push((key.to_string(), decode(&after[1..1 + close])));
        i += eq + 1 + lead + 1 + close + 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_reads_attributes_and_skips_comments() {
        let xml = r#"<?xml version="1.0"?>
<!-- <joint name="commented" type="ball"/> -->
<robot name="r">
  <joint name='a &amp; b' type="revolute"><parent link="x"/></joint>
  <joint name="c"
         type="fixed"/>
  <transmission><joint name="t"/></transmission>
</robot>"#;
        let tags = tags_named(xml, "joint");
        assert_eq!(tags.len(), 3);
        assert_eq!(tags[0].attr("name"), Some("a & b"));
        assert_eq!(tags[0].attr("type"), Some("revolute"));
        assert_eq!(tags[1].attr("type"), Some("fixed"));
        assert_eq!(tags[2].attr("type"), None);
        assert_eq!(tags_named(xml, "parent")[0].attr("link"), Some("x"));
    }
}
