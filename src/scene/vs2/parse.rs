//! Reading a View2D 2D input file: its records, line by line, then the references
//! between its surfaces, as View2D's reader checks them.

use super::bases::split_bases;
use super::error::ImportError;
use super::model::{Vs2, Vs2Surface};
use super::record::{At, Record, C_FIELDS, G_FIELDS, O_FIELDS, S_FIELDS, V_FIELDS};
use crate::geometry::DVec2;
use crate::scene::{
    self, quote, Lines, Location, TextLine, MAX_ABS_COORDINATE, MAX_FILE_BYTES, MAX_LINE_BYTES,
};

/// An `S`/`O` record before its references are resolved.
struct Raw {
    surface: Vs2Surface,
    obs: Option<At<i64>>,
    base: Option<At<i64>>,
    combine: Option<At<i64>>,
    name_column: usize,
}

/// What the records read so far hold.
#[derive(Default)]
struct Records {
    title: String,
    /// The `C` record's `encl` field and the record's line.
    control: Option<(At<i64>, usize)>,
    vertices: Vec<DVec2>,
    raws: Vec<Raw>,
    first_o_line: Option<usize>,
}

/// Read and check a View2D 2D input file; `file` names it in error messages.
///
/// A file may end without `End of data` (View2D reads to the end of the file then), but
/// only at a line ending: a file that stops in the middle of a line with no end record
/// was cut short (View2D itself drops the word the file ends in), and is refused at the
/// point where it ends, whatever its last record would have been read as.
pub fn parse_vs2(bytes: &[u8], file: &str) -> Result<Vs2, ImportError> {
    scene::lines::check_size(bytes.len() as u64, MAX_FILE_BYTES, file)?;
    let mut records = Records::default();
    let mut last_line = 1usize;
    // Line by line, so that whatever follows `End of data` is never looked at (View2D
    // ignores it), not even for UTF-8.
    let start = scene::lines::text_start(bytes);
    let body = bytes.get(start..).unwrap_or_default();
    // The line the file ends in, if it ends in the middle of one.
    let cut_line = (!body.is_empty() && !body.ends_with(b"\n") && !body.ends_with(b"\r"))
        .then(|| 1 + body.iter().filter(|&&b| b == b'\n').count());
    let truncated = |line: &TextLine| ImportError::Truncated {
        at: line.at(line.text.len()),
        line: line.number,
    };
    let mut end_of_data = false;
    for line in Lines::new(bytes, start, file).final_carriage_return_ends_line() {
        let line = line?;
        last_line = line.number;
        let is_cut = cut_line == Some(line.number);
        line.check_length(MAX_LINE_BYTES)?;
        line.check_carriage_return()?;
        let Some(record) = Record::new(line) else {
            if is_cut {
                return Err(truncated(&line));
            }
            continue;
        };
        match records.read(&record) {
            Ok(Flow::EndOfData) => {
                end_of_data = true;
                break;
            }
            Ok(Flow::Next) if is_cut => return Err(truncated(&line)),
            Ok(Flow::Next) => {}
            Err(_) if is_cut => return Err(truncated(&line)),
            Err(e) => return Err(e),
        }
    }
    let mut vs2 = records.finish(file, last_line)?;
    vs2.end_of_data = end_of_data;
    Ok(vs2)
}

/// Whether reading goes on after a record.
#[derive(PartialEq)]
enum Flow {
    Next,
    EndOfData,
}

impl Records {
    fn read(&mut self, r: &Record) -> Result<Flow, ImportError> {
        let (start, first) = r.word(0);
        match r.kind {
            '!' | '/' => {}
            'E' | '*' => return Ok(Flow::EndOfData),
            'T' => {
                let text = r.line.text.get(start + first.len()..).unwrap_or_default();
                self.title = text.trim_matches([' ', '\t']).to_string();
            }
            'C' => self.control(r)?,
            'G' => geometry(r)?,
            'X' => return Err(ImportError::Transformation { at: r.at(start) }),
            'V' => self.vertex(r)?,
            'S' | 'O' => self.surface(r)?,
            _ => {
                return Err(ImportError::UnknownRecord {
                    at: r.at(start),
                    text: quote(first),
                })
            }
        }
        Ok(Flow::Next)
    }

    /// `C encl list eps maxr [minr] emit`: only `encl` matters to the conversion.
    fn control(&mut self, r: &Record) -> Result<(), ImportError> {
        if let Some((_, first_line)) = self.control {
            return Err(ImportError::DuplicateControl {
                at: r.word_at(0),
                first_line,
            });
        }
        r.check_count(&[5, 6], C_FIELDS)?;
        let encl = r.int(1, "encl")?;
        // View2D's flag is 0 or 1: any other number is a typo, not "closed".
        if !(0..=1).contains(&encl.value) {
            let (start, text) = r.word(1);
            return Err(ImportError::OutOfRange {
                at: r.at(start),
                record: 'C',
                field: "encl",
                text: quote(text),
                range: "0 or 1 (1: the surfaces close an enclosure)".into(),
            });
        }
        r.int(2, "list")?;
        r.real(3, "eps", f64::MAX)?;
        r.int(4, "maxr")?;
        r.int(5, if r.words.len() == 7 { "minr" } else { "emit" })?;
        if r.words.len() == 7 {
            r.int(6, "emit")?;
        }
        self.control = Some((encl, r.line.number));
        Ok(())
    }

    /// `V n x y`.
    fn vertex(&mut self, r: &Record) -> Result<(), ImportError> {
        r.check_count(&[3], V_FIELDS)?;
        let n = r.int(1, "n")?;
        if n.value != self.vertices.len() as i64 + 1 {
            return Err(ImportError::Sequence {
                at: r.word_at(1),
                record: 'V',
                n: n.value,
                expected: self.vertices.len() + 1,
            });
        }
        let x = r.real(2, "x", MAX_ABS_COORDINATE)?;
        let y = r.real(3, "y", MAX_ABS_COORDINATE)?;
        self.vertices.push(DVec2::new(x, y));
        Ok(())
    }

    /// Vertex reference `k` of a surface record, and the vertex.
    fn vertex_of(
        &self,
        r: &Record,
        k: usize,
        field: &'static str,
    ) -> Result<(At<i64>, DVec2), ImportError> {
        let v = r.int(k, field)?;
        match usize::try_from(v.value)
            .ok()
            .and_then(|i| i.checked_sub(1))
            .and_then(|i| self.vertices.get(i))
        {
            Some(&p) => Ok((v, p)),
            None => Err(ImportError::UnknownVertex {
                at: r.word_at(k),
                field,
                n: v.value,
                count: self.vertices.len(),
            }),
        }
    }

    /// `S n v1 v2 obs bas cmb emit name` or `O n v1 v2`.
    fn surface(&mut self, r: &Record) -> Result<(), ImportError> {
        let obstruction = r.kind == 'O';
        if obstruction {
            r.check_count(&[3], O_FIELDS)?;
            self.first_o_line.get_or_insert(r.line.number);
        } else {
            if let Some(o_line) = self.first_o_line {
                return Err(ImportError::SurfaceAfterObstruction {
                    at: r.word_at(0),
                    o_line,
                });
            }
            r.check_count(&[8], S_FIELDS)?;
        }
        let n = r.int(1, "n")?;
        if n.value != self.raws.len() as i64 + 1 {
            return Err(ImportError::Sequence {
                at: r.word_at(1),
                record: r.kind,
                n: n.value,
                expected: self.raws.len() + 1,
            });
        }
        let (v1, p1) = self.vertex_of(r, 2, "v1")?;
        let (_, p2) = self.vertex_of(r, 3, "v2")?;
        let number = self.raws.len() + 1;
        // The vertices were checked as coordinates; what is left of the scene's rule
        // for a segment is its length.
        if scene::check_segment(&crate::geometry::Segment::new(p1, p2)).is_err() {
            return Err(ImportError::ZeroLength {
                at: r.word_at(3),
                n: number,
                x: format!("{:?}", p1.x),
                y: format!("{:?}", p1.y),
            });
        }
        let mut raw = Raw {
            surface: Vs2Surface {
                number,
                v1: p1,
                v2: p2,
                obstruction,
                obs: 0,
                base: 0,
                combine: 0,
                emissivity: 0.0,
                name: String::new(),
                line: r.line.number,
                column: v1.column,
            },
            obs: None,
            base: None,
            combine: None,
            name_column: 1,
        };
        if !obstruction {
            raw.obs = Some(r.int(4, "obs")?);
            raw.base = Some(r.int(5, "bas")?);
            raw.combine = Some(r.int(6, "cmb")?);
            raw.surface.emissivity = r.real(7, "emit", f64::MAX)?;
            let (name_start, name) = r.word(8);
            raw.name_column = r.line.column(name_start);
            raw.surface.name = name.to_string();
        }
        self.raws.push(raw);
        Ok(())
    }

    /// The file as a whole, once its records are read: `last_line` is the last line
    /// read.
    fn finish(mut self, file: &str, last_line: usize) -> Result<Vs2, ImportError> {
        let Some((encl, _)) = self.control.take() else {
            return Err(ImportError::NoControl {
                at: Location::new(file, last_line, 1),
            });
        };
        if self.raws.is_empty() {
            return Err(ImportError::Empty {
                at: Location::new(file, 1, 1),
            });
        }
        let radiating = self.raws.iter().filter(|r| !r.surface.obstruction).count();
        // References, as View2D's reader checks them.
        // The last surface before the current one that is no subsurface.
        let mut last_plain = 0usize;
        for k in 0..self.raws.len() {
            resolve_obs(&mut self.raws, k, radiating, file)?;
            resolve_base(&mut self.raws, k, last_plain, file)?;
            if self.raws[k].surface.base == 0 {
                last_plain = k + 1;
            }
            resolve_combine(&mut self.raws, k, file)?;
        }
        for r in &self.raws {
            let s = &r.surface;
            if !s.obstruction {
                check_name(&s.name, Location::new(file, s.line, r.name_column))?;
            }
        }
        let enclosure = encl.value != 0;
        if enclosure && radiating == 0 {
            return Err(ImportError::EnclosureWithoutSurfaces {
                at: encl.location(file),
            });
        }
        let vs2 = Vs2 {
            title: self.title,
            enclosure,
            vertices: self.vertices,
            surfaces: self.raws.into_iter().map(|r| r.surface).collect(),
            end_of_data: true,
        };
        // Subsurface geometry is checked here so that every refusal comes from the reader.
        split_bases(&vs2, file)?;
        Ok(vs2)
    }
}

/// `G 2`: only 2D files convert.
fn geometry(r: &Record) -> Result<(), ImportError> {
    r.check_count(&[1], G_FIELDS)?;
    let g = r.int(1, "geometry")?;
    if g.value != 2 {
        let (start, text) = r.word(1);
        return Err(ImportError::Geometry {
            at: r.at(start),
            text: quote(text),
            why: if g.value == 3 {
                "3D geometry cannot be converted (penumbra is 2D; this is a View3D file)"
            } else {
                "the geometry must be 2 (a 2D file)"
            },
        });
    }
    Ok(())
}

/// `obs` of surface `k`: 0 or an `O` surface (`radiating` `S` surfaces come first).
fn resolve_obs(
    raws: &mut [Raw],
    k: usize,
    radiating: usize,
    file: &str,
) -> Result<(), ImportError> {
    let all = raws.len();
    let Some(o) = raws[k].obs.clone() else {
        return Ok(());
    };
    if o.value != 0 && !(o.value > radiating as i64 && o.value <= all as i64) {
        return Err(ImportError::BadReference {
            at: o.location(file),
            field: "obs",
            n: o.value,
            why: if all > radiating {
                format!(
                    "must be 0 or the number of an O surface ({} to {all})",
                    radiating + 1
                )
            } else {
                "must be 0 or the number of an O surface (the file has none)".into()
            },
        });
    }
    raws[k].surface.obs = o.value as usize;
    Ok(())
}

/// `bas` of surface `k`: 0 or an earlier surface, with only subsurfaces between
/// (`last_plain` is the last surface before `k` that is no subsurface).
fn resolve_base(
    raws: &mut [Raw],
    k: usize,
    last_plain: usize,
    file: &str,
) -> Result<(), ImportError> {
    let number = k + 1;
    let Some(b) = raws[k].base.clone().filter(|b| b.value != 0) else {
        return Ok(());
    };
    let bad = |why: String| ImportError::BadReference {
        at: b.location(file),
        field: "bas",
        n: b.value,
        why,
    };
    if b.value < 0 || b.value as usize >= number {
        return Err(bad(format!(
            "a subsurface must come after its base (an earlier S surface{})",
            earlier(number)
        )));
    }
    let bi = b.value as usize;
    // View2D's rule: only subsurfaces (of any base, so nested ones too) stand between
    // a subsurface and its base. A subsurface may have subsurfaces of its own: each
    // surface then excludes its direct subsurfaces, as View2D's `Separate` does.
    if last_plain > bi {
        return Err(bad(format!(
            "a subsurface must come right after its base or after other subsurfaces (surface {last_plain} is between)"
        )));
    }
    raws[k].surface.base = bi;
    Ok(())
}

/// `cmb` of surface `k`: 0 or an earlier surface that is not combined itself.
fn resolve_combine(raws: &mut [Raw], k: usize, file: &str) -> Result<(), ImportError> {
    let number = k + 1;
    let Some(c) = raws[k].combine.clone().filter(|c| c.value != 0) else {
        return Ok(());
    };
    let bad = |why: String| ImportError::BadReference {
        at: c.location(file),
        field: "cmb",
        n: c.value,
        why,
    };
    if c.value < 0 || c.value as usize >= number {
        return Err(bad(format!(
            "must combine into an earlier S surface{}",
            earlier(number)
        )));
    }
    let ci = c.value as usize;
    let into = raws[ci - 1].surface.combine;
    if into != 0 {
        return Err(bad(format!(
            "surface {ci} is itself combined into surface {into} (no chains: combine into {into})"
        )));
    }
    raws[k].surface.combine = ci;
    Ok(())
}

/// The surfaces before surface `number`, for messages.
fn earlier(number: usize) -> String {
    match number {
        0 | 1 => ": there is none before surface 1".into(),
        2 => ", 1".into(),
        n => format!(", 1 to {}", n - 1),
    }
}

/// What a penumbra name may not hold (formats/scene.md S-NAME): checked on View2D's
/// names before conversion.
fn check_name(name: &str, at: Location) -> Result<(), ImportError> {
    let why = if name.len() > scene::MAX_NAME_BYTES - 12 {
        // Room for the `@N` or `~N` suffixes within the scene format's 256 bytes.
        Some("longer than 244 bytes")
    } else if name.contains(['=', '#']) {
        Some("'=' and '#' cannot be in a penumbra surface name")
    } else if name.chars().any(char::is_control) {
        Some("control characters cannot be in a surface name")
    } else {
        None
    };
    match why {
        Some(why) => Err(ImportError::BadName {
            at,
            text: quote(name),
            why,
        }),
        None => Ok(()),
    }
}
