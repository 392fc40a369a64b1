//! BVH (Biovision Hierarchy) reader.
//!
//! Accepts any joint tree with 3 or 6 channels on any joint (position channels
//! on non-root joints too), any rotation order, tabs or spaces, CRLF line ends
//! and a UTF-8 BOM. Every error names the line and what was expected. Joint
//! names are single tokens, as every exporter we know writes them.

use gesture_core::error::InputError;

/// One animation channel, in the order CHANNELS lists it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    fn parse(s: &str) -> Option<Self> {
        // Exporters disagree on case ("Xrotation", "XROTATION").
        match s.to_ascii_lowercase().as_str() {
            "xposition" => Some(Self::Xposition),
            "yposition" => Some(Self::Yposition),
            "zposition" => Some(Self::Zposition),
            "xrotation" => Some(Self::Xrotation),
            "yrotation" => Some(Self::Yrotation),
            "zrotation" => Some(Self::Zrotation),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Xposition => "Xposition",
            Self::Yposition => "Yposition",
            Self::Zposition => "Zposition",
            Self::Xrotation => "Xrotation",
            Self::Yrotation => "Yrotation",
            Self::Zrotation => "Zrotation",
        }
    }

    pub fn is_rotation(self) -> bool {
        matches!(self, Self::Xrotation | Self::Yrotation | Self::Zrotation)
    }
}

/// One joint of the hierarchy (End Sites are kept on their parent).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    /// Index of the parent joint; `None` for the root.
    pub parent: Option<usize>,
    /// OFFSET from the parent, in the file's length unit (usually cm).
    pub offset: [f64; 3],
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel within a frame.
    pub first_channel: usize,
    /// OFFSET of the End Site child, if the joint has one.
    pub end_site: Option<[f64; 3]>,
}

/// A parsed BVH file.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// Joints in file order (parents before children).
    pub joints: Vec<Joint>,
    /// Seconds per frame, as written after `Frame Time:`.
    pub frame_time: f64,
    /// Channel values, frame-major: `frames * channels_per_frame()` values.
    pub motion: Vec<f32>,
}

impl Bvh {
    pub fn channels_per_frame(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    pub fn num_frames(&self) -> usize {
        let c = self.channels_per_frame();
        self.motion.len().checked_div(c).unwrap_or(0)
    }

    /// Frames per second (1 / Frame Time).
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// Channel values of frame `i`.
    pub fn frame(&self, i: usize) -> &[f32] {
        let c = self.channels_per_frame();
        &self.motion[i * c..(i + 1) * c]
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
}

/// BVH text for `b`: the same hierarchy and channel order, tab-indented,
/// `Frame Time` as parsed, channel values in the shortest form that reads
/// back to the same f32 (so `parse(write(b)) == b`).
pub fn write(b: &Bvh) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(b.motion.len() * 10 + 4096);
    s.push_str("HIERARCHY\n");
    let children = |j: usize| (0..b.joints.len()).filter(move |&c| b.joints[c].parent == Some(j));
    fn joint(
        b: &Bvh,
        j: usize,
        depth: usize,
        s: &mut String,
        children: &dyn Fn(usize) -> Vec<usize>,
    ) {
        let ind = "\t".repeat(depth);
        let jt = &b.joints[j];
        let kind = if jt.parent.is_none() { "ROOT" } else { "JOINT" };
        let _ = writeln!(s, "{ind}{kind} {}", jt.name);
        let _ = writeln!(s, "{ind}{{");
        let [x, y, z] = jt.offset;
        let _ = writeln!(s, "{ind}\tOFFSET {x} {y} {z}");
        let names: Vec<&str> = jt.channels.iter().map(|c| c.name()).collect();
        let _ = writeln!(s, "{ind}\tCHANNELS {} {}", names.len(), names.join(" "));
        for c in children(j) {
            joint(b, c, depth + 1, s, children);
        }
        if let Some([x, y, z]) = jt.end_site {
            let _ = writeln!(
                s,
                "{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET {x} {y} {z}\n{ind}\t}}"
            );
        }
        let _ = writeln!(s, "{ind}}}");
    }
    let kids = |j: usize| children(j).collect::<Vec<_>>();
    if !b.joints.is_empty() {
        joint(b, 0, 0, &mut s, &kids);
    }
    let _ = writeln!(
        s,
        "MOTION\nFrames: {}\nFrame Time: {}",
        b.num_frames(),
        b.frame_time
    );
    let c = b.channels_per_frame();
    if c > 0 {
        for frame in b.motion.chunks(c) {
            for (i, v) in frame.iter().enumerate() {
                if i > 0 {
                    s.push(' ');
                }
                let _ = write!(s, "{v}");
            }
            s.push('\n');
        }
    }
    s
}

/// Parse BVH text.
pub fn parse(text: &str) -> Result<Bvh, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let mut tokens = Tokens::new(&mut lines);

    match tokens.next() {
        Some((_, t)) if t.eq_ignore_ascii_case("HIERARCHY") => {}
        Some((line, t)) => return Err(at(line, format!("expected HIERARCHY, found '{t}'"))),
        None => return Err(InputError::at("line 1", "empty file: expected HIERARCHY")),
    }
    let mut joints = Vec::new();
    match tokens.next() {
        Some((_, t)) if t.eq_ignore_ascii_case("ROOT") => {}
        Some((line, t)) => return Err(at(line, format!("expected ROOT, found '{t}'"))),
        None => return Err(tokens.eof("ROOT")),
    }
    parse_joint(&mut tokens, &mut joints, None)?;
    let mut channels = 0;
    for j in &mut joints {
        j.first_channel = channels;
        channels += j.channels.len();
    }

    match tokens.next() {
        Some((_, t)) if t.eq_ignore_ascii_case("MOTION") => {}
        Some((line, t)) => {
            return Err(at(
                line,
                format!("expected MOTION after the hierarchy, found '{t}'"),
            ));
        }
        None => return Err(tokens.eof("MOTION")),
    }
    // The rest is line based: "Frames: N", "Frame Time: T", then one frame a line.
    let (line, rest) = tokens.rest_of_line_or_next()?;
    let frames = parse_header_value(line, rest, "Frames:")?;
    let frames: usize = frames.parse().map_err(|_| {
        at(
            line,
            format!("expected a frame count after 'Frames:', found '{frames}'"),
        )
    })?;
    let (line, rest) = tokens.rest_of_line_or_next()?;
    let ft = parse_header_value(line, rest, "Frame Time:")?;
    let frame_time: f64 = ft.parse().map_err(|_| {
        at(
            line,
            format!("expected seconds after 'Frame Time:', found '{ft}'"),
        )
    })?;
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return Err(at(line, format!("Frame Time must be positive, found {ft}")));
    }

    let mut motion = Vec::with_capacity(frames.saturating_mul(channels).min(1 << 28));
    let mut seen = 0usize;
    let mut last_line = line;
    let mut lines = lines.peekable();
    // A file cut off while being written ends inside a line; a short final
    // line that does end in a newline is a wrong channel count instead.
    let cut_short = !text.ends_with('\n');
    while let Some((line, l)) = lines.next() {
        last_line = line;
        if l.trim().is_empty() {
            continue;
        }
        if seen == frames {
            return Err(at(
                line,
                format!("more frame lines than the {frames} that 'Frames:' declares"),
            ));
        }
        let before = motion.len();
        // Frame lines hold ASCII numbers: the ASCII split is the faster, and a
        // stray non-ASCII space stays in a token that the number parse names.
        for tok in l.split_ascii_whitespace() {
            let v: f32 = match tok.parse() {
                Ok(v) => v,
                // A number cut in half at the very end of the file.
                Err(_) if cut_short && lines.peek().is_none() => {
                    return Err(truncated(line, frames, seen));
                }
                Err(_) => return Err(at(line, format!("expected a number, found '{tok}'"))),
            };
            if !v.is_finite() {
                return Err(at(line, format!("channel value is not finite: '{tok}'")));
            }
            motion.push(v);
        }
        let got = motion.len() - before;
        if got != channels {
            if got < channels && cut_short && lines.peek().is_none() {
                return Err(truncated(line, frames, seen));
            }
            return Err(at(
                line,
                format!(
                    "frame {} has {got} values, the hierarchy declares {channels} channels",
                    seen + 1
                ),
            ));
        }
        seen += 1;
    }
    if seen < frames {
        return Err(truncated(last_line, frames, seen));
    }
    Ok(Bvh {
        joints,
        frame_time,
        motion,
    })
}

fn truncated(line: usize, frames: usize, complete: usize) -> InputError {
    at(
        line,
        format!(
            "truncated: 'Frames:' declares {frames} frames, the file ends after {complete} complete ones"
        ),
    )
}

fn at(line: usize, message: impl Into<String>) -> InputError {
    InputError::at(format!("line {line}"), message)
}

fn parse_header_value<'a>(line: usize, rest: &'a str, key: &str) -> Result<&'a str, InputError> {
    let norm: String = rest.split_whitespace().collect::<Vec<_>>().join(" ");
    if norm
        .get(..key.len())
        .is_some_and(|k| k.eq_ignore_ascii_case(key))
    {
        // Return the slice of `rest` after the key's colon.
        let idx = rest.find(':').map(|i| i + 1).unwrap_or(rest.len());
        Ok(rest[idx..].trim())
    } else {
        Err(at(
            line,
            format!("expected '{key}', found '{}'", rest.trim()),
        ))
    }
}

fn parse_joint(
    tokens: &mut Tokens<'_, '_>,
    joints: &mut Vec<Joint>,
    parent: Option<usize>,
) -> Result<(), InputError> {
    let (line, name) = tokens.next().ok_or_else(|| tokens.eof("a joint name"))?;
    if name == "{" {
        return Err(at(line, "expected a joint name before '{'"));
    }
    let index = joints.len();
    joints.push(Joint {
        name: name.to_string(),
        parent,
        offset: [0.0; 3],
        channels: Vec::new(),
        first_channel: 0,
        end_site: None,
    });
    tokens.expect("{")?;
    let mut has_offset = false;
    loop {
        let (line, t) = tokens.next().ok_or_else(|| tokens.eof("'}'"))?;
        match t.to_ascii_uppercase().as_str() {
            "OFFSET" => {
                joints[index].offset = tokens.vec3()?;
                has_offset = true;
            }
            "CHANNELS" => {
                let (nline, n) = tokens.next().ok_or_else(|| tokens.eof("a channel count"))?;
                let n: usize = n
                    .parse()
                    .map_err(|_| at(nline, format!("expected a channel count, found '{n}'")))?;
                if n > 6 {
                    return Err(at(nline, format!("{n} channels on one joint; at most 6")));
                }
                let mut chans = Vec::with_capacity(n);
                for _ in 0..n {
                    let (cline, c) = tokens.next().ok_or_else(|| tokens.eof("a channel name"))?;
                    let ch = Channel::parse(c).ok_or_else(|| {
                        at(
                            cline,
                            format!("unknown channel '{c}' (expected X/Y/Z position or rotation)"),
                        )
                    })?;
                    if chans.contains(&ch) {
                        return Err(at(cline, format!("channel {c} listed twice")));
                    }
                    chans.push(ch);
                }
                joints[index].channels = chans;
            }
            "JOINT" => parse_joint(tokens, joints, Some(index))?,
            "END" => {
                let (sline, s) = tokens.next().ok_or_else(|| tokens.eof("Site"))?;
                if !s.eq_ignore_ascii_case("Site") {
                    return Err(at(sline, format!("expected 'End Site', found 'End {s}'")));
                }
                tokens.expect("{")?;
                tokens.expect_keyword("OFFSET")?;
                joints[index].end_site = Some(tokens.vec3()?);
                tokens.expect("}")?;
            }
            "}" => break,
            _ => {
                return Err(at(
                    line,
                    format!(
                        "unexpected '{t}' in joint '{}': expected OFFSET, CHANNELS, JOINT, End Site or '}}'",
                        joints[index].name
                    ),
                ));
            }
        }
    }
    if !has_offset {
        return Err(at(
            line,
            format!("joint '{}' has no OFFSET", joints[index].name),
        ));
    }
    Ok(())
}

/// Whitespace tokens with their line numbers, over the hierarchy section.
struct Tokens<'a, 'l> {
    lines: &'l mut dyn Iterator<Item = (usize, &'a str)>,
    current: Option<(usize, std::str::SplitWhitespace<'a>, &'a str)>,
    last_line: usize,
}

impl<'a, 'l> Tokens<'a, 'l> {
    fn new(lines: &'l mut dyn Iterator<Item = (usize, &'a str)>) -> Self {
        Self {
            lines,
            current: None,
            last_line: 1,
        }
    }

    fn next(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some((line, it, _)) = &mut self.current
                && let Some(t) = it.next()
            {
                return Some((*line, t));
            }
            let (line, l) = self.lines.next()?;
            self.last_line = line;
            self.current = Some((line, l.split_whitespace(), l));
        }
    }

    /// After MOTION: the next non-empty line, whole (header lines hold spaces).
    fn rest_of_line_or_next(&mut self) -> Result<(usize, &'a str), InputError> {
        // Anything left on the MOTION line itself counts as the next line.
        if let Some((line, it, _)) = &mut self.current {
            let rest: Vec<&str> = it.by_ref().collect();
            if !rest.is_empty() {
                let line = *line;
                return Err(at(
                    line,
                    format!("unexpected '{}' after MOTION", rest.join(" ")),
                ));
            }
        }
        self.current = None;
        for (line, l) in &mut *self.lines {
            self.last_line = line;
            if !l.trim().is_empty() {
                return Ok((line, l));
            }
        }
        Err(self.eof("'Frames:' and 'Frame Time:'"))
    }

    fn expect(&mut self, want: &str) -> Result<(), InputError> {
        match self.next() {
            Some((_, t)) if t == want => Ok(()),
            Some((line, t)) => Err(at(line, format!("expected '{want}', found '{t}'"))),
            None => Err(self.eof(&format!("'{want}'"))),
        }
    }

    fn expect_keyword(&mut self, want: &str) -> Result<(), InputError> {
        match self.next() {
            Some((_, t)) if t.eq_ignore_ascii_case(want) => Ok(()),
            Some((line, t)) => Err(at(line, format!("expected {want}, found '{t}'"))),
            None => Err(self.eof(want)),
        }
    }

    fn vec3(&mut self) -> Result<[f64; 3], InputError> {
        let mut v = [0.0; 3];
        for x in &mut v {
            let (line, t) = self.next().ok_or_else(|| self.eof("an OFFSET value"))?;
            *x = t
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| at(line, format!("expected a number in OFFSET, found '{t}'")))?;
        }
        Ok(v)
    }

    fn eof(&self, what: &str) -> InputError {
        at(self.last_line, format!("file ends early: expected {what}"))
    }
}

#[cfg(test)]
mod tests;
