//! PNG output for hevx's own plots: a small rasteriser for the subset of SVG that
//! [`crate::plot`] writes (`rect`, `line`, `path` with M/L, `circle`, `text` with anchors and the
//! −90° rotation of axis titles), a 5×7 bitmap font (letters drawn as capitals), and a PNG
//! encoder (stored deflate blocks, CRC-32, Adler-32). No raster library is needed.

/// An RGB canvas.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<[f32; 3]>,
}

impl Canvas {
    fn blend(&mut self, x: i64, y: i64, c: [f32; 3], a: f32) {
        if x < 0 || y < 0 || x as usize >= self.w || y as usize >= self.h {
            return;
        }
        let p = &mut self.px[y as usize * self.w + x as usize];
        for k in 0..3 {
            p[k] = p[k] * (1.0 - a) + c[k] * a;
        }
    }

    fn disk(&mut self, cx: f64, cy: f64, r: f64, c: [f32; 3], a: f32) {
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                if d <= r {
                    self.blend(x, y, c, a);
                }
            }
        }
    }

    fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: f64, c: [f32; 3]) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()) * 2.0).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
            if width <= 1.0 {
                self.blend(x.floor() as i64, y.floor() as i64, c, 1.0);
            } else {
                self.disk(x, y, width / 2.0, c, 1.0);
            }
        }
    }
}

/// 5×7 glyphs, rows top to bottom, '#' = ink.
fn glyph(ch: char) -> Option<[&'static str; 7]> {
    Some(match ch.to_ascii_uppercase() {
        '0' => [
            ".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###.",
        ],
        '1' => [
            "..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###.",
        ],
        '2' => [
            ".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####",
        ],
        '3' => [
            "####.", "....#", "....#", ".###.", "....#", "....#", "####.",
        ],
        '4' => [
            "...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#.",
        ],
        '5' => [
            "#####", "#....", "####.", "....#", "....#", "#...#", ".###.",
        ],
        '6' => [
            ".###.", "#....", "#....", "####.", "#...#", "#...#", ".###.",
        ],
        '7' => [
            "#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#...",
        ],
        '8' => [
            ".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###.",
        ],
        '9' => [
            ".###.", "#...#", "#...#", ".####", "....#", "....#", ".###.",
        ],
        'A' => [
            ".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#",
        ],
        'B' => [
            "####.", "#...#", "#...#", "####.", "#...#", "#...#", "####.",
        ],
        'C' => [
            ".###.", "#...#", "#....", "#....", "#....", "#...#", ".###.",
        ],
        'D' => [
            "####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####.",
        ],
        'E' => [
            "#####", "#....", "#....", "####.", "#....", "#....", "#####",
        ],
        'F' => [
            "#####", "#....", "#....", "####.", "#....", "#....", "#....",
        ],
        'G' => [
            ".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####",
        ],
        'H' => [
            "#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#",
        ],
        'I' => [
            ".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###.",
        ],
        'J' => [
            "..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##..",
        ],
        'K' => [
            "#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#",
        ],
        'L' => [
            "#....", "#....", "#....", "#....", "#....", "#....", "#####",
        ],
        'M' => [
            "#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#",
        ],
        'N' => [
            "#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#",
        ],
        'O' => [
            ".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###.",
        ],
        'P' => [
            "####.", "#...#", "#...#", "####.", "#....", "#....", "#....",
        ],
        'Q' => [
            ".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#",
        ],
        'R' => [
            "####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#",
        ],
        'S' => [
            ".####", "#....", "#....", ".###.", "....#", "....#", "####.",
        ],
        'T' => [
            "#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#..",
        ],
        'U' => [
            "#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###.",
        ],
        'V' => [
            "#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#..",
        ],
        'W' => [
            "#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#.",
        ],
        'X' => [
            "#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#",
        ],
        'Y' => [
            "#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#..",
        ],
        'Z' => [
            "#####", "....#", "...#.", "..#..", ".#...", "#....", "#####",
        ],
        '.' => [
            ".....", ".....", ".....", ".....", ".....", ".##..", ".##..",
        ],
        ',' => [
            ".....", ".....", ".....", ".....", ".##..", "..#..", ".#...",
        ],
        ':' => [
            ".....", ".##..", ".##..", ".....", ".##..", ".##..", ".....",
        ],
        '-' | '−' | '–' => [
            ".....", ".....", ".....", "#####", ".....", ".....", ".....",
        ],
        '+' => [
            ".....", "..#..", "..#..", "#####", "..#..", "..#..", ".....",
        ],
        '=' => [
            ".....", ".....", "#####", ".....", "#####", ".....", ".....",
        ],
        '_' => [
            ".....", ".....", ".....", ".....", ".....", ".....", "#####",
        ],
        '%' => [
            "##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##",
        ],
        '/' => [
            ".....", "....#", "...#.", "..#..", ".#...", "#....", ".....",
        ],
        '(' => [
            "...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#.",
        ],
        ')' => [
            ".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#...",
        ],
        '[' => [
            ".###.", ".#...", ".#...", ".#...", ".#...", ".#...", ".###.",
        ],
        ']' => [
            ".###.", "...#.", "...#.", "...#.", "...#.", "...#.", ".###.",
        ],
        '<' => [
            "...#.", "..#..", ".#...", "#....", ".#...", "..#..", "...#.",
        ],
        '>' => [
            ".#...", "..#..", "...#.", "....#", "...#.", "..#..", ".#...",
        ],
        '\'' => [
            "..#..", "..#..", ".....", ".....", ".....", ".....", ".....",
        ],
        '²' => [
            ".##..", "...#.", "..#..", ".###.", ".....", ".....", ".....",
        ],
        '·' => [
            ".....", ".....", ".....", "..#..", ".....", ".....", ".....",
        ],
        ' ' => [
            ".....", ".....", ".....", ".....", ".....", ".....", ".....",
        ],
        _ => return None,
    })
}

#[allow(clippy::too_many_arguments)]
fn text(
    cv: &mut Canvas,
    s: &str,
    x: f64,
    y: f64,
    size: f64,
    anchor: &str,
    rotate: bool,
    c: [f32; 3],
) {
    let scale = (size / 9.0).max(1.0);
    let adv = 6.0 * scale;
    let width = adv * s.chars().count() as f64;
    let start = match anchor {
        "middle" => -width / 2.0,
        "end" => -width,
        _ => 0.0,
    };
    for (i, ch) in s.chars().enumerate() {
        let Some(g) = glyph(ch).or_else(|| glyph('?').or(None)) else {
            continue;
        };
        for (row, line) in g.iter().enumerate() {
            for (col, b) in line.bytes().enumerate() {
                if b != b'#' {
                    continue;
                }
                // Along the text (u) and down (v), in pixels from the anchor; baseline at v = 0.
                let u = start + i as f64 * adv + col as f64 * scale;
                let v = (row as f64 - 7.0) * scale;
                let (px, py) = if rotate {
                    (x + v, y - u)
                } else {
                    (x + u, y + v)
                };
                for dy in 0..scale.round() as i64 {
                    for dx in 0..scale.round() as i64 {
                        cv.blend(px as i64 + dx, py as i64 + dy, c, 1.0);
                    }
                }
            }
        }
    }
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = tag[i..].find('"')? + i;
    Some(&tag[i..j])
}

fn num(tag: &str, name: &str) -> Option<f64> {
    attr(tag, name)?.trim().parse().ok()
}

fn color(s: Option<&str>) -> Option<[f32; 3]> {
    let s = s?.trim();
    if s == "none" {
        return None;
    }
    let named = |r: u8, g: u8, b: u8| Some([r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0]);
    match s {
        "white" => named(255, 255, 255),
        "black" => named(0, 0, 0),
        _ if s.starts_with('#') && s.len() == 7 => {
            let h = |k: usize| u8::from_str_radix(&s[k..k + 2], 16).ok();
            named(h(1)?, h(3)?, h(5)?)
        }
        _ => named(0, 0, 0),
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// Rasterises an SVG written by [`crate::plot`] and encodes it as PNG.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, String> {
    let head = svg.find("<svg").ok_or("not an SVG document")?;
    let tag_end = svg[head..].find('>').ok_or("unterminated <svg>")? + head;
    let root = &svg[head..=tag_end];
    let w = num(root, "width").ok_or("the <svg> has no width")? as usize;
    let h = num(root, "height").ok_or("the <svg> has no height")? as usize;
    let mut cv = Canvas {
        w,
        h,
        px: vec![[1.0; 3]; w * h],
    };
    let mut rest = &svg[tag_end + 1..];
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        let end = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[..=end];
        let name: String = tag[1..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        let stroke = color(attr(tag, "stroke"));
        let sw = num(tag, "stroke-width").unwrap_or(1.0);
        let fill = attr(tag, "fill");
        let alpha = num(tag, "fill-opacity").unwrap_or(1.0) as f32;
        match name.as_str() {
            "rect" => {
                let (x, y) = (num(tag, "x").unwrap_or(0.0), num(tag, "y").unwrap_or(0.0));
                let (rw, rh) = (
                    num(tag, "width").unwrap_or(0.0),
                    num(tag, "height").unwrap_or(0.0),
                );
                if let Some(c) = color(fill.or(Some("black"))) {
                    for py in y.round() as i64..(y + rh).round() as i64 {
                        for px in x.round() as i64..(x + rw).round() as i64 {
                            cv.blend(px, py, c, alpha);
                        }
                    }
                }
                if let Some(c) = stroke {
                    for (a, b, cc, d) in [
                        (x, y, x + rw, y),
                        (x, y + rh, x + rw, y + rh),
                        (x, y, x, y + rh),
                        (x + rw, y, x + rw, y + rh),
                    ] {
                        cv.line(a, b, cc, d, sw, c);
                    }
                }
            }
            "line" => {
                if let (Some(c), Some(x1), Some(y1), Some(x2), Some(y2)) = (
                    stroke,
                    num(tag, "x1"),
                    num(tag, "y1"),
                    num(tag, "x2"),
                    num(tag, "y2"),
                ) {
                    cv.line(x1, y1, x2, y2, sw, c);
                }
            }
            "path" | "polyline" => {
                let pts: Vec<(f64, f64)> = attr(tag, "d")
                    .or_else(|| attr(tag, "points"))
                    .unwrap_or("")
                    .split(|c: char| c == 'M' || c == 'L' || c.is_whitespace())
                    .filter_map(|p| {
                        let (a, b) = p.split_once(',')?;
                        Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
                    })
                    .collect();
                if let Some(c) = stroke {
                    for w2 in pts.windows(2) {
                        cv.line(w2[0].0, w2[0].1, w2[1].0, w2[1].1, sw, c);
                    }
                }
            }
            "circle" => {
                let (cx, cy, r) = (
                    num(tag, "cx").unwrap_or(0.0),
                    num(tag, "cy").unwrap_or(0.0),
                    num(tag, "r").unwrap_or(1.0),
                );
                if let Some(c) = stroke {
                    cv.disk(cx, cy, r + sw / 2.0, c, 1.0);
                }
                if let Some(c) = color(fill.or(Some("black"))) {
                    cv.disk(cx, cy, r, c, alpha);
                }
            }
            "text" => {
                let close = rest.find("</text>").ok_or("unterminated <text>")?;
                let body = unescape(&rest[end + 1..close]);
                let size = num(tag, "font-size").unwrap_or(12.0);
                let anchor = attr(tag, "text-anchor").unwrap_or("start");
                let rotate = attr(tag, "transform").is_some_and(|t| t.contains("rotate(-90"));
                let c = color(fill).unwrap_or([0.0; 3]);
                text(
                    &mut cv,
                    &body,
                    num(tag, "x").unwrap_or(0.0),
                    num(tag, "y").unwrap_or(0.0),
                    size,
                    anchor,
                    rotate,
                    c,
                );
            }
            _ => {}
        }
        rest = &rest[end + 1..];
    }
    Ok(encode_png(&cv))
}

fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

fn adler32(data: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for &x in data {
        a = (a + u32::from(x)) % 65521;
        b = (b + a) % 65521;
    }
    (b << 16) | a
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let mut body = kind.to_vec();
    body.extend_from_slice(data);
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc32(&body).to_be_bytes());
}

fn encode_png(cv: &Canvas) -> Vec<u8> {
    let mut raw = Vec::with_capacity(cv.h * (cv.w * 3 + 1));
    for y in 0..cv.h {
        raw.push(0); // no filter
        for x in 0..cv.w {
            for k in 0..3 {
                raw.push((cv.px[y * cv.w + x][k].clamp(0.0, 1.0) * 255.0).round() as u8);
            }
        }
    }
    // zlib stream of stored (uncompressed) deflate blocks.
    let mut z = vec![0x78, 0x01];
    let blocks: Vec<&[u8]> = raw.chunks(65_535).collect();
    for (i, b) in blocks.iter().enumerate() {
        z.push(u8::from(i + 1 == blocks.len()));
        z.extend_from_slice(&(b.len() as u16).to_le_bytes());
        z.extend_from_slice(&(!(b.len() as u16)).to_le_bytes());
        z.extend_from_slice(b);
    }
    z.extend_from_slice(&adler32(&raw).to_be_bytes());
    let mut out = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&(cv.w as u32).to_be_bytes());
    ihdr.extend_from_slice(&(cv.h as u32).to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8-bit RGB
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &z);
    chunk(&mut out, b"IEND", &[]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_match_reference_values() {
        // CRC-32 and Adler-32 of "123456789" (the standard check values).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(adler32(b"Wikipedia"), 0x11E6_0398);
    }

    #[test]
    fn rasterises_a_plot() {
        let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20"><rect width="40" height="20" fill="white"/><line x1="0" y1="10" x2="39" y2="10" stroke="#ff0000"/><circle cx="5" cy="5" r="2" fill="#0000ff"/><text x="20" y="18" text-anchor="middle">A1</text></svg>"##;
        let png = svg_to_png(svg).unwrap();
        assert_eq!(&png[..8], &[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A]);
        // IHDR: 40 × 20, 8-bit RGB.
        assert_eq!(&png[16..24], &[0, 0, 0, 40, 0, 0, 0, 20]);
        assert_eq!(png[24], 8);
        assert_eq!(png[25], 2);
        // The decoded pixel rows (stored blocks: the bytes are there verbatim).
        // Signature 8, IHDR chunk 25, IDAT length and type 8, zlib header 2, block header 5.
        let row = |y: usize| 8 + 25 + 8 + 2 + 5 + y * (40 * 3 + 1);
        let px = |x: usize, y: usize| &png[row(y) + 1 + 3 * x..row(y) + 4 + 3 * x];
        assert_eq!(px(20, 10), &[255, 0, 0]); // on the red line
        assert_eq!(px(5, 5), &[0, 0, 255]); // the blue dot
        assert_eq!(px(30, 2), &[255, 255, 255]); // background
    }
}
