//! PLY (the Stanford polygon format): the x, y, z of its `vertex` element.
//!
//! **Header.** `ply`, `format ascii|binary_little_endian|binary_big_endian 1.0`, then
//! `element NAME COUNT` each followed by its `property TYPE NAME` and
//! `property list COUNT_TYPE ITEM_TYPE NAME` lines, `comment` and `obj_info` lines anywhere,
//! `end_header`. Types: `char uchar short ushort int uint float double` and their
//! `int8 ... float64` spellings.
//!
//! **Body.** Elements in header order, each instance its properties in order (binary: packed;
//! ascii: whitespace-separated values, conventionally one instance a line, a list its count
//! then its items). Elements before `vertex` are skipped value by value (a list by its count);
//! those after it (faces, usually) are not read at all. x, y and z may be any scalar type, in any
//! order among the vertex's other properties, which are skipped.

use std::path::Path;

use super::error::CloudReadError;
use super::scalar::{Endian, Scalar};
use super::{lines, CloudFormat, LoadedCloud, PointSink, IN_MEMORY};

/// Reads PLY from memory (errors name the file `<bytes>`).
pub fn read_ply_bytes(bytes: &[u8]) -> Result<LoadedCloud, CloudReadError> {
    read(bytes).map_err(|e| e.in_file(Path::new(IN_MEMORY)))
}

/// Reads PLY; errors name no file yet.
pub(crate) fn read(bytes: &[u8]) -> Result<LoadedCloud, CloudReadError> {
    let header = parse_header(bytes)?;
    let vertex = header.elements.iter().position(|e| e.name == "vertex").ok_or(CloudReadError::MissingElement { path: Default::default(), element: "vertex" })?;
    let coords = coords(&header.elements[vertex])?;
    let body = bytes.get(header.body_offset..).unwrap_or_default();
    let (before, element) = (&header.elements[..vertex], &header.elements[vertex]);
    let sink = match header.format {
        CloudFormat::PlyAscii => read_ascii(body, header.body_line, before, element, &coords)?,
        CloudFormat::PlyBinaryBigEndian => read_binary(body, Endian::Big, before, element, &coords)?,
        _ => read_binary(body, Endian::Little, before, element, &coords)?,
    };
    Ok(sink.finish(None, header.format))
}

/// One property of an element.
#[derive(Debug, Clone)]
enum Property {
    Scalar { name: String, ty: Scalar },
    List { name: String, count: Scalar, item: Scalar },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

/// One element as the header declares it.
#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

/// The parsed header.
#[derive(Debug)]
struct Header {
    format: CloudFormat,
    elements: Vec<Element>,
    /// Line of `end_header`, from 1.
    body_line: usize,
    body_offset: usize,
}

/// Reads the header up to and including `end_header`.
fn parse_header(bytes: &[u8]) -> Result<Header, CloudReadError> {
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    let (mut pos, mut line) = (0, 0);
    while pos < bytes.len() {
        line += 1;
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |i| pos + i);
        let text = std::str::from_utf8(&bytes[pos..end]).map_err(|_| CloudReadError::header(line, "not text: is the header cut short before end_header?"))?;
        pos = (end + 1).min(bytes.len());
        let words: Vec<&str> = text.split_ascii_whitespace().collect();
        match words.as_slice() {
            _ if line == 1 => {
                if words != ["ply"] {
                    return Err(CloudReadError::header(1, "not a PLY file: the first line is not `ply`"));
                }
            }
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", kind, _version] => {
                format = Some(match *kind {
                    "ascii" => CloudFormat::PlyAscii,
                    "binary_little_endian" => CloudFormat::PlyBinaryLittleEndian,
                    "binary_big_endian" => CloudFormat::PlyBinaryBigEndian,
                    _ => return Err(CloudReadError::unknown_kind(line, kind)),
                });
            }
            ["element", name, count] => {
                let count = count.parse::<u64>().map_err(|_| CloudReadError::header(line, format!("element {name}: count `{count}` is not a whole number")))?;
                elements.push(Element { name: name.to_string(), count, properties: Vec::new() });
            }
            ["property", ..] => {
                let element = elements.last_mut().ok_or_else(|| CloudReadError::header(line, "a property before any element"))?;
                element.properties.push(property(line, &words[1..])?);
            }
            ["end_header"] => {
                let format = format.ok_or_else(|| CloudReadError::header(line, "no format line"))?;
                return Ok(Header { format, elements, body_line: line, body_offset: pos });
            }
            _ => return Err(CloudReadError::header(line, format!("cannot read `{}`", text.trim()))),
        }
    }
    Err(CloudReadError::header(line, "the header ends before end_header"))
}

/// A `property` line's words after `property`.
fn property(line: usize, words: &[&str]) -> Result<Property, CloudReadError> {
    let ty = |name: &str, field: &str| Scalar::from_ply(name).ok_or_else(|| CloudReadError::unsupported_type(field, name));
    match words {
        ["list", count, item, name] => {
            let count = ty(count, name)?;
            if !count.is_integer() {
                return Err(CloudReadError::unsupported_type(name, format!("list count {count:?}")));
            }
            Ok(Property::List { name: name.to_string(), count, item: ty(item, name)? })
        }
        [t, name] => Ok(Property::Scalar { name: name.to_string(), ty: ty(t, name)? }),
        _ => Err(CloudReadError::header(line, format!("cannot read `property {}`", words.join(" ")))),
    }
}

/// Where x, y, z are among the vertex's properties, and their types.
fn coords(vertex: &Element) -> Result<[(usize, Scalar); 3], CloudReadError> {
    let mut found = [None; 3];
    for (i, p) in vertex.properties.iter().enumerate() {
        let Some(k) = ["x", "y", "z"].iter().position(|&c| c == p.name()) else { continue };
        match p {
            _ if found[k].is_some() => return Err(CloudReadError::unsupported_field(p.name(), "a second vertex property of that name")),
            Property::List { .. } => return Err(CloudReadError::unsupported_field(p.name(), "a list: a coordinate is one value per vertex")),
            Property::Scalar { ty, .. } => found[k] = Some((i, *ty)),
        }
    }
    let get = |k: usize, name: &'static str| found[k].ok_or(CloudReadError::missing_field(name));
    Ok([get(0, "x")?, get(1, "y")?, get(2, "z")?])
}

/// A binary body: the elements before `vertex` skipped, then the vertices read.
fn read_binary(body: &[u8], e: Endian, before: &[Element], vertex: &Element, coords: &[(usize, Scalar); 3]) -> Result<PointSink, CloudReadError> {
    let mut at = 0usize;
    // An element without properties takes no bytes, however many instances it declares.
    for element in before.iter().filter(|e| !e.properties.is_empty()) {
        for _ in 0..element.count {
            for p in &element.properties {
                at = skip_binary(body, at, e, p)?;
            }
        }
    }
    let fixed: Option<usize> = vertex.properties.iter().map(|p| if let Property::Scalar { ty, .. } = p { Some(ty.size()) } else { None }).sum();
    let count = usize::try_from(vertex.count).unwrap_or(usize::MAX);
    // A vertex without lists has a fixed size: the body must hold them all before any is read.
    if let Some(size) = fixed {
        let need = (size as u64).saturating_mul(vertex.count).saturating_add(at as u64);
        if (body.len() as u64) < need {
            return Err(CloudReadError::truncated("PLY vertices", need, body.len()));
        }
    }
    let mut sink = PointSink::with_capacity(count, body.len().saturating_sub(at) / 3 + 1);
    let mut starts = vec![0usize; vertex.properties.len()];
    for _ in 0..vertex.count {
        for (p, start) in vertex.properties.iter().zip(starts.iter_mut()) {
            *start = at;
            at = skip_binary(body, at, e, p)?;
        }
        let mut point = [0f32; 3];
        for (v, (i, ty)) in point.iter_mut().zip(coords) {
            *v = ty.read_f32(&body[starts[*i]..], e).ok_or_else(|| CloudReadError::truncated("PLY vertex", at as u64, body.len()))?;
        }
        sink.push(point);
    }
    Ok(sink)
}

/// The offset after property `p` of an instance starting at `at`.
fn skip_binary(body: &[u8], at: usize, e: Endian, p: &Property) -> Result<usize, CloudReadError> {
    let end = match p {
        Property::Scalar { ty, .. } => at as u64 + ty.size() as u64,
        Property::List { count, item, .. } => {
            let n = body.get(at..).and_then(|b| count.read_count(b, e)).ok_or_else(|| CloudReadError::truncated("PLY list count", at as u64 + count.size() as u64, body.len()))?;
            (at as u64 + count.size() as u64).saturating_add(n.saturating_mul(item.size() as u64))
        }
    };
    if end > body.len() as u64 {
        return Err(CloudReadError::truncated("PLY element", end, body.len()));
    }
    Ok(end as usize)
}

/// Whitespace-separated values of an ascii body with their lines.
struct Tokens<'a> {
    lines: Box<dyn Iterator<Item = (usize, &'a [u8])> + 'a>,
    current: Option<(usize, std::str::SplitAsciiWhitespace<'a>)>,
    first_line: usize,
}

impl<'a> Tokens<'a> {
    fn new(body: &'a [u8], first_line: usize) -> Self {
        Tokens { lines: Box::new(lines(body)), current: None, first_line }
    }

    /// The next value and its line, `None` at the end of the body.
    fn next(&mut self) -> Result<Option<(&'a str, usize)>, CloudReadError> {
        loop {
            if let Some((line, words)) = &mut self.current {
                if let Some(w) = words.next() {
                    return Ok(Some((w, *line)));
                }
            }
            let Some((k, raw)) = self.lines.next() else { return Ok(None) };
            let line = self.first_line + k;
            let text = std::str::from_utf8(raw).map_err(|_| CloudReadError::parse(line, "not text"))?;
            self.current = Some((line, text.split_ascii_whitespace()));
        }
    }
}

/// An ascii body: the elements before `vertex` skipped, then the vertices read.
fn read_ascii(body: &[u8], body_line: usize, before: &[Element], vertex: &Element, coords: &[(usize, Scalar); 3]) -> Result<PointSink, CloudReadError> {
    let mut tokens = Tokens::new(body, body_line);
    for element in before.iter().filter(|e| !e.properties.is_empty()) {
        for done in 0..element.count {
            for p in &element.properties {
                skip_ascii(&mut tokens, p, element, done)?;
            }
        }
    }
    // The shortest vertex is "0 0 0\n".
    let mut sink = PointSink::with_capacity(usize::try_from(vertex.count).unwrap_or(usize::MAX), body.len() / 6 + 1);
    for done in 0..vertex.count {
        let mut point = [0f32; 3];
        for (i, p) in vertex.properties.iter().enumerate() {
            match coords.iter().position(|(k, _)| *k == i) {
                Some(c) => {
                    let (tok, line) = tokens.next()?.ok_or_else(|| CloudReadError::count("PLY vertex instances", vertex.count, done))?;
                    point[c] = tok.parse::<f32>().map_err(|_| CloudReadError::parse(line, format!("`{tok}` is not a number ({})", ["x", "y", "z"][c])))?;
                }
                None => skip_ascii(&mut tokens, p, vertex, done)?,
            }
        }
        sink.push(point);
    }
    Ok(sink)
}

/// Skips property `p` of the `done`-th instance of `element`.
fn skip_ascii(tokens: &mut Tokens<'_>, p: &Property, element: &Element, done: u64) -> Result<(), CloudReadError> {
    let short = || CloudReadError::count(if element.name == "vertex" { "PLY vertex instances" } else { "PLY element instances before the vertices" }, element.count, done);
    let (tok, line) = tokens.next()?.ok_or_else(short)?;
    if let Property::List { name, .. } = p {
        let n = tok.parse::<u64>().map_err(|_| CloudReadError::parse(line, format!("list `{name}`: count `{tok}` is not a whole number")))?;
        for _ in 0..n {
            tokens.next()?.ok_or_else(short)?;
        }
    }
    Ok(())
}

#[cfg(test)]
#[path = "ply_tests.rs"]
mod tests;
