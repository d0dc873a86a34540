//! The SVG writer: the same paths as the pixmap, as `<path>` elements.

use std::fmt::Write as _;

use tiny_skia::{Color, LineCap, LineJoin};

use super::items::Item;
use super::shapes::{Ink, Pass, Shape};
use crate::teach::font::{svg_path_data, write_number};

/// `#rrggbb` of a color.
pub(crate) fn hex(c: Color) -> String {
    let u = c.to_color_u8();
    format!("#{:02x}{:02x}{:02x}", u.red(), u.green(), u.blue())
}

pub(crate) fn fill_attrs(c: Color) -> String {
    let mut s = format!(r#" fill="{}""#, hex(c));
    if c.alpha() < 1.0 {
        s.push_str(r#" fill-opacity=""#);
        write_number(&mut s, c.alpha());
        s.push('"');
    }
    s
}

pub(crate) fn write_shape(svg: &mut String, shape: &Shape) {
    let _ = write!(svg, r#"<path d="{}""#, svg_path_data(&shape.path));
    match &shape.ink {
        Ink::Fill(c) => svg.push_str(&fill_attrs(*c)),
        Ink::Stroke {
            color,
            width,
            cap,
            join,
            dash,
        } => {
            let _ = write!(svg, r#" fill="none" stroke="{}""#, hex(*color));
            if color.alpha() < 1.0 {
                svg.push_str(r#" stroke-opacity=""#);
                write_number(svg, color.alpha());
                svg.push('"');
            }
            svg.push_str(r#" stroke-width=""#);
            write_number(svg, *width);
            svg.push('"');
            let cap = match cap {
                LineCap::Butt => "butt",
                LineCap::Round => "round",
                LineCap::Square => "square",
            };
            let join = match join {
                LineJoin::Round => "round",
                LineJoin::Bevel => "bevel",
                LineJoin::Miter | LineJoin::MiterClip => "miter",
            };
            let _ = write!(svg, r#" stroke-linecap="{cap}" stroke-linejoin="{join}""#);
            if let Some(d) = dash {
                svg.push_str(r#" stroke-dasharray=""#);
                for (i, v) in d.iter().enumerate() {
                    if i > 0 {
                        svg.push(' ');
                    }
                    write_number(svg, *v);
                }
                svg.push('"');
            }
        }
    }
    svg.push_str("/>\n");
}

/// Escapes text for XML content and attribute values.
pub(crate) fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c if c.is_control() => {}
            c => out.push(c),
        }
    }
    out
}

/// The opening tag of an item's group in a pass (`label` for the shapes of its label).
pub(crate) fn group_open(item: &Item, pass: Pass, label: bool) -> String {
    if label {
        let text = item.label().map_or("", |l| l.text.as_str());
        return format!("<g class=\"label\"><title>{}</title>\n", xml_escape(text));
    }
    let class = match (pass, item) {
        (Pass::Halo, _) => "halo",
        (_, Item::Line { .. }) => "line",
        (_, Item::Arrow { .. }) => "arrow",
        (_, Item::Arc { .. }) => "arc",
        (_, Item::Text { .. }) => "text",
        (_, Item::Dot { .. }) => "dot",
        (_, Item::Polygon { .. }) => "polygon",
        (_, Item::Icon { .. }) => "icon",
    };
    match item {
        Item::Arrow {
            kind: Some(kind), ..
        } => format!("<g class=\"{class}\" data-vector=\"{kind}\">\n"),
        Item::Text { text, .. } if pass == Pass::Text => {
            format!("<g class=\"{class}\"><title>{}</title>\n", xml_escape(text))
        }
        _ => format!("<g class=\"{class}\">\n"),
    }
}
