//! PLY surfaces: ASCII and binary (little/big endian) read, binary little-endian write.
//!
//! Reads the `vertex` element's `x y z` (and `nx ny nz` when present) and the
//! `face` element's `vertex_indices` (or `vertex_index`) list, fanning polygons.

use std::io::Write;
use std::path::Path;

use meshmatch_mesh::Surface;

use crate::text::{binary, invalid, syntax, write_atomic};
use crate::{Error, Warning};

#[derive(Clone, Copy, PartialEq)]
enum Enc {
    Ascii,
    Le,
    Be,
}

#[derive(Clone, Copy)]
struct Scalar {
    size: usize,
    float: bool,
    signed: bool,
}

fn scalar(name: &str) -> Option<Scalar> {
    let (size, float, signed) = match name {
        "char" | "int8" => (1, false, true),
        "uchar" | "uint8" => (1, false, false),
        "short" | "int16" => (2, false, true),
        "ushort" | "uint16" => (2, false, false),
        "int" | "int32" => (4, false, true),
        "uint" | "uint32" => (4, false, false),
        "float" | "float32" => (4, true, true),
        "double" | "float64" => (8, true, true),
        _ => return None,
    };
    Some(Scalar { size, float, signed })
}

struct Prop {
    name: String,
    ty: Scalar,
    list_count: Option<Scalar>,
}

struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

struct Reader<'a> {
    path: &'a Path,
    b: &'a [u8],
    pos: usize,
    enc: Enc,
    line: usize,
    toks: std::vec::IntoIter<&'a str>,
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
}

impl<'a> Reader<'a> {
    fn next(&mut self, ty: Scalar, what: &str) -> Result<f64, Error> {
        match self.enc {
            Enc::Ascii => loop {
                if let Some(t) = self.toks.next() {
                    return t
                        .parse::<f64>()
                        .map_err(|_| syntax(self.path, self.line, format!("{what}: '{t}' is not a number")));
                }
                let (i, l) = self.lines.next().ok_or_else(|| {
                    syntax(self.path, self.line, format!("file ends where {what} was expected"))
                })?;
                self.line = i + 1;
                self.toks = l.split_whitespace().collect::<Vec<_>>().into_iter();
            },
            enc => {
                let end = self.pos + ty.size;
                let raw = self.b.get(self.pos..end).ok_or_else(|| {
                    binary(self.path, self.pos, format!("file ends where {what} was expected"))
                })?;
                let mut a = [0u8; 8];
                a[..ty.size].copy_from_slice(raw);
                if enc == Enc::Be {
                    a[..ty.size].reverse();
                }
                self.pos = end;
                Ok(match (ty.size, ty.float, ty.signed) {
                    (4, true, _) => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    (8, true, _) => f64::from_le_bytes(a),
                    (1, _, true) => a[0] as i8 as f64,
                    (1, _, false) => a[0] as f64,
                    (2, _, true) => i16::from_le_bytes([a[0], a[1]]) as f64,
                    (2, _, false) => u16::from_le_bytes([a[0], a[1]]) as f64,
                    (4, _, true) => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    _ => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                })
            }
        }
    }

    fn here(&self, message: String) -> Error {
        if self.enc == Enc::Ascii {
            syntax(self.path, self.line, message)
        } else {
            binary(self.path, self.pos, message)
        }
    }
}

/// Parses a PLY file.
pub(crate) fn parse(path: &Path, b: &[u8]) -> Result<Surface, Error> {
    let end = b
        .windows(10)
        .position(|w| w == b"end_header")
        .ok_or_else(|| invalid(path, "no 'end_header' line"))?;
    let header = String::from_utf8_lossy(&b[..end]);
    let mut lines = header.lines().enumerate();
    if lines.next().map(|(_, l)| l.trim()) != Some("ply") {
        return Err(syntax(path, 1, "not a PLY file: the first line must be 'ply'"));
    }
    let mut enc = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, l) in lines {
        let line = i + 1;
        let t: Vec<&str> = l.split_whitespace().collect();
        match t.first().copied() {
            Some("format") => {
                enc = Some(match t.get(1).copied() {
                    Some("ascii") => Enc::Ascii,
                    Some("binary_little_endian") => Enc::Le,
                    Some("binary_big_endian") => Enc::Be,
                    other => return Err(syntax(path, line, format!("unknown PLY format {other:?}"))),
                })
            }
            Some("element") => {
                let (Some(name), Some(n)) = (t.get(1), t.get(2)) else {
                    return Err(syntax(path, line, "'element' needs a name and a count"));
                };
                let count = n
                    .parse()
                    .map_err(|_| syntax(path, line, format!("element count '{n}' is not an integer")))?;
                elements.push(Element { name: name.to_string(), count, props: Vec::new() });
            }
            Some("property") => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| syntax(path, line, "'property' before any 'element'"))?;
                let prop = if t.get(1) == Some(&"list") {
                    let (Some(c), Some(v), Some(n)) = (t.get(2), t.get(3), t.get(4)) else {
                        return Err(syntax(
                            path,
                            line,
                            "'property list' needs count type, value type and name",
                        ));
                    };
                    let count = scalar(c)
                        .filter(|s| !s.float)
                        .ok_or_else(|| syntax(path, line, format!("bad list count type '{c}'")))?;
                    let ty = scalar(v).ok_or_else(|| syntax(path, line, format!("unknown type '{v}'")))?;
                    Prop { name: n.to_string(), ty, list_count: Some(count) }
                } else {
                    let (Some(ty), Some(n)) = (t.get(1), t.get(2)) else {
                        return Err(syntax(path, line, "'property' needs a type and a name"));
                    };
                    let ty = scalar(ty).ok_or_else(|| syntax(path, line, format!("unknown type '{ty}'")))?;
                    Prop { name: n.to_string(), ty, list_count: None }
                };
                el.props.push(prop);
            }
            _ => {}
        }
    }
    let enc = enc.ok_or_else(|| invalid(path, "no 'format' line in the header"))?;
    let mut body = end + 10;
    while body < b.len() && b[body] != b'\n' {
        body += 1;
    }
    body += 1;
    let header_lines = header.lines().count() + 1;
    let text = if enc == Enc::Ascii {
        std::str::from_utf8(b.get(body..).unwrap_or(&[]))
            .map_err(|e| binary(path, body + e.valid_up_to(), "ASCII PLY body is not text"))?
    } else {
        ""
    };
    let mut r = Reader {
        path,
        b,
        pos: body,
        enc,
        line: header_lines,
        toks: Vec::new().into_iter(),
        lines: text.lines().enumerate(),
    };
    // Line numbers in the body continue after the header.
    let mut vertices = Vec::new();
    let mut normals = Vec::new();
    let mut tris = Vec::new();
    for el in &elements {
        let find = |n: &str| el.props.iter().position(|p| p.name == n);
        let (xi, yi, zi) = (find("x"), find("y"), find("z"));
        let normal_idx = (find("nx"), find("ny"), find("nz"));
        let face_idx = find("vertex_indices").or_else(|| find("vertex_index"));
        let mut vals = vec![0.0; el.props.len()];
        // Each item of an element with properties takes at least one byte.
        if el.props.is_empty() {
            continue;
        }
        if el.count > b.len() {
            return Err(invalid(
                path,
                format!(
                    "element '{}': {} items is more than a {}-byte file holds",
                    el.name,
                    el.count,
                    b.len()
                ),
            ));
        }
        for item in 0..el.count {
            let mut list: Vec<usize> = Vec::new();
            for (k, p) in el.props.iter().enumerate() {
                match p.list_count {
                    None => vals[k] = r.next(p.ty, &p.name)?,
                    Some(ct) => {
                        let n = r.next(ct, "list length")?;
                        if !(0.0..=1e6).contains(&n) {
                            return Err(r.here(format!("{} {item}: list length {n}", el.name)));
                        }
                        let keep = Some(k) == face_idx && el.name == "face";
                        for _ in 0..n as usize {
                            let v = r.next(p.ty, &p.name)?;
                            if keep {
                                if v < 0.0 || v.fract() != 0.0 {
                                    return Err(r.here(format!(
                                        "face {item}: vertex index {v} is not a non-negative integer"
                                    )));
                                }
                                list.push(v as usize);
                            }
                        }
                    }
                }
            }
            if el.name == "vertex" {
                let (Some(x), Some(y), Some(z)) = (xi, yi, zi) else {
                    return Err(invalid(path, "vertex element without x, y, z properties"));
                };
                let p = [vals[x], vals[y], vals[z]];
                if !p.iter().all(|c| c.is_finite()) {
                    return Err(r.here(format!("vertex {item}: coordinate {p:?} is not finite")));
                }
                vertices.push(p);
                if let (Some(a), Some(b2), Some(c)) = normal_idx {
                    normals.push([vals[a], vals[b2], vals[c]]);
                }
            } else if el.name == "face" && list.len() >= 3 {
                for k in 1..list.len() - 1 {
                    tris.push([list[0], list[k], list[k + 1]]);
                }
            }
        }
    }
    if vertices.is_empty() {
        return Err(invalid(path, "no vertices"));
    }
    if let Some(t) = tris.iter().find(|t| t.iter().any(|&v| v >= vertices.len())) {
        return Err(invalid(
            path,
            format!("face {t:?} refers to a vertex beyond the {} vertices", vertices.len()),
        ));
    }
    let normals = (!normals.is_empty()).then_some(normals);
    Ok(Surface { vertices, triangles: tris, normals })
}

/// Writes a binary little-endian PLY with double coordinates (and normals when present).
pub(crate) fn write(s: &Surface, path: &Path) -> Result<Vec<Warning>, Error> {
    if s.vertices.len() > i32::MAX as usize {
        return Err(invalid(path, "more vertices than PLY int indices can hold"));
    }
    write_atomic(path, |w| {
        writeln!(w, "ply\nformat binary_little_endian 1.0\ncomment meshmatch surface")?;
        writeln!(
            w,
            "element vertex {}\nproperty double x\nproperty double y\nproperty double z",
            s.vertices.len()
        )?;
        if s.normals.is_some() {
            writeln!(w, "property double nx\nproperty double ny\nproperty double nz")?;
        }
        writeln!(
            w,
            "element face {}\nproperty list uchar int vertex_indices\nend_header",
            s.triangles.len()
        )?;
        for (i, p) in s.vertices.iter().enumerate() {
            for x in p {
                w.write_all(&x.to_le_bytes())?;
            }
            if let Some(n) = &s.normals {
                for x in &n[i] {
                    w.write_all(&x.to_le_bytes())?;
                }
            }
        }
        for t in &s.triangles {
            w.write_all(&[3])?;
            for &v in t {
                w.write_all(&(v as i32).to_le_bytes())?;
            }
        }
        Ok(())
    })?;
    Ok(Vec::new())
}
