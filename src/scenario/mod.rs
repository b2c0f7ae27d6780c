//! Scenario files: the serde boundary. A TOML file is parsed once ([`mod@file`]) and validated
//! into the domain types below; nothing downstream re-checks them.
//!
//! Every user error is a one-line [`ScenarioError`] naming the file, the key path, the value
//! and what is allowed. Settings that a later version implements are parsed, and selecting them
//! fails with a "not implemented yet" error instead of being ignored.

mod error;
pub mod file;

use std::path::{Path, PathBuf};

pub mod bounds;

pub use error::ScenarioError;
use file::{ScenarioFile, SectionFile};

use crate::excitation::{Excitation, SpecContext};
use crate::model::{DrillString, MassMatrix, MeshResolution, Section, TopBoundary};

/// Largest element count a scenario may ask for (200 m at 1 mm; the modal tables, checks and
/// time steps stay within seconds and a few hundred MB up to this size).
pub const MAX_ELEMENTS: usize = 200_000;

/// Damping model of the string: a model type ([`crate::model::Damping`]), validated here.
pub use crate::model::Damping;

/// Time-integration method named in the scenario: the solver's [`crate::solver::Method`],
/// carried unchanged to the kernel.
pub use crate::solver::Method as MethodChoice;

/// `[integration]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct IntegrationSettings {
    /// Method.
    pub method: MethodChoice,
    /// Time step in seconds; `None` = automatic.
    pub dt_s: Option<f64>,
    /// Duration in seconds; `None` = the command's default.
    pub duration_s: Option<f64>,
    /// Highest frequency of interest in Hz; `None` = from the excitation spectrum.
    pub max_frequency_hz: Option<f64>,
    /// Target relative frequency error; `None` = a tenth of the damping ratio.
    pub frequency_error_target: Option<f64>,
}

/// A probe along the string.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// Label.
    pub name: String,
    /// Depth from the top in metres, within `[0, l]`.
    pub depth_m: f64,
}

/// `[output]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSettings {
    /// MCAP path, if given in the file.
    pub path: Option<PathBuf>,
    /// Folder of the CSV tables, if given in the file (`crate::output::csv`).
    pub csv: Option<PathBuf>,
    /// Sample rate of probes, force and energy in Hz; `None` = default.
    pub sample_rate_hz: Option<f64>,
    /// Full-field snapshot rate in Hz; `None` = default.
    pub field_rate_hz: Option<f64>,
    /// Probes.
    pub probes: Vec<Probe>,
}

/// `[mesh]`, validated: `None` fields are chosen automatically by the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshChoice {
    /// Element count or size.
    pub resolution: Option<MeshResolution>,
    /// Mass matrix.
    pub mass: Option<MassMatrix>,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// The file it came from.
    pub file: PathBuf,
    /// The file's text (stored in outputs).
    pub text: String,
    /// The string.
    pub string: DrillString,
    /// Mesh choice.
    pub mesh: MeshChoice,
    /// Top boundary.
    pub top: TopBoundary,
    /// Constant feed force on the top node along +x, N.
    pub feed_force_n: f64,
    /// Damping.
    pub damping: Damping,
    /// The excitation `F(t)` on the bottom node.
    pub excitation: Excitation,
    /// Time integration.
    pub integration: IntegrationSettings,
    /// Output.
    pub output: OutputSettings,
    /// The piston-bit-rock model driving the bottom (`bottom.kind = "contact"`); when present,
    /// `excitation` is not used by `run`.
    pub contact: Option<crate::contact::ContactSpec>,
    /// Every file the scenario was read from: the scenario file itself and the CSV tables it
    /// names (outputs must never replace one: `crate::output::safe`).
    pub input_files: Vec<PathBuf>,
    /// The hammer's blow energy, J (`[hammer]`), `None` when not declared.
    pub blow_energy_j: Option<f64>,
    /// Yield strength per section (top to bottom, as `string.sections`), Pa; `None` where the
    /// section gives none (`string.sections[i].yield_strength_pa`).
    pub yield_strength_pa: Vec<Option<f64>>,
    /// Blow-timing variability (`[blow_timing]`) of the prescribed force or of the contact
    /// model's launches, `None` = regular.
    pub blow_timing: Option<crate::excitation::jitter::JitterSpec>,
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text =
            bounds::read_text_capped(path, bounds::MAX_SCENARIO_BYTES).map_err(|source| {
                ScenarioError::Io {
                    file: path.to_path_buf(),
                    source,
                }
            })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates scenario text; `file` is used in messages and for relative paths.
    pub fn from_toml(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let raw = parse(text, file)?;
        validate(raw, text, file)
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Every key of a parsed document with its dotted path (`damping.ratio`,
/// `string.sections[0].length_m`) and the span of the key in the text.
fn key_spans(
    table: &toml::de::DeTable,
    prefix: &str,
    out: &mut Vec<(String, std::ops::Range<usize>)>,
) {
    for (key, value) in table.iter() {
        let path = if prefix.is_empty() {
            key.get_ref().to_string()
        } else {
            format!("{prefix}.{}", key.get_ref())
        };
        match value.get_ref() {
            toml::de::DeValue::Table(t) => key_spans(t, &path, out),
            toml::de::DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    if let toml::de::DeValue::Table(t) = item.get_ref() {
                        key_spans(t, &format!("{path}[{i}]"), out);
                    }
                }
            }
            _ => {}
        }
        out.push((path, key.span()));
    }
}

/// A TOML parse error that is toml's "duplicate key", located: `(line, key path, message)`
/// naming the line of the first occurrence (shared by the scenario and sweep spec parsers);
/// `None` for other errors or a key that cannot be located.
pub(crate) fn duplicate_key_of(text: &str, e: &toml::de::Error) -> Option<(usize, String, String)> {
    if e.message().trim() != "duplicate key" {
        return None;
    }
    let span = e.span()?;
    duplicate_key_at(text, span)
}

/// toml's "duplicate key" (a table header or a key given twice; `span` is the second key):
/// the line, the key path and a one-line message with the line of the first occurrence;
/// `None` if the key cannot be located (the plain syntax error is reported then).
fn duplicate_key_at(text: &str, span: std::ops::Range<usize>) -> Option<(usize, String, String)> {
    const MARKER: &str = "dthsim-duplicate-key-marker";
    let raw = text.get(span.clone())?;
    if text.contains(MARKER) {
        return None;
    }
    // The key path: parse the text again with the second key renamed to a unique marker, which
    // puts it in its table without a clash, and look the marker up.
    let marked = format!("{}{MARKER}{}", &text[..span.start], &text[span.end..]);
    let (doc, _) = toml::de::DeTable::parse_recoverable(&marked);
    let mut keys = vec![];
    key_spans(doc.get_ref(), "", &mut keys);
    let parent = keys.iter().find_map(|(path, _)| {
        path.strip_suffix(MARKER)
            .filter(|p| p.is_empty() || p.ends_with('.'))
    })?;
    let name = raw
        .strip_prefix('"')
        .and_then(|r| r.strip_suffix('"'))
        .or_else(|| raw.strip_prefix('\'').and_then(|r| r.strip_suffix('\'')))
        .unwrap_or(raw);
    let path = format!("{parent}{name}");
    // The first occurrence: a key given again is dropped by the parser (the first stays in the
    // recovered document), a table header given again replaces the first (which is then found
    // in the text before this line).
    let line_start = text[..span.start].rfind('\n').map_or(0, |i| i + 1);
    let earlier = |text: &str| {
        let (doc, _) = toml::de::DeTable::parse_recoverable(text);
        let mut keys = vec![];
        key_spans(doc.get_ref(), "", &mut keys);
        keys.into_iter()
            .find(|(p, s)| *p == path && s.start < span.start)
            .map(|(_, s)| s.start)
    };
    let first = earlier(text)
        .or_else(|| earlier(&text[..line_start]))
        .map(|start| format!(" (first at line {})", line_of(text, start)))
        .unwrap_or_default();
    let message = if text[line_start..].trim_start().starts_with('[') {
        format!("duplicate table{first}: a table may be given only once")
    } else {
        format!("duplicate key{first}: a key may be given only once per table")
    };
    Some((line_of(text, span.start), path, message))
}

fn parse(text: &str, file: &Path) -> Result<ScenarioFile, ScenarioError> {
    let de = toml::Deserializer::parse(text).map_err(|e| {
        duplicate_key_of(text, &e)
            .map(|(line, key, message)| ScenarioError::Schema {
                file: file.to_path_buf(),
                line,
                key,
                message,
            })
            .unwrap_or_else(|| ScenarioError::Syntax {
                file: file.to_path_buf(),
                line: e.span().map(|s| line_of(text, s.start)).unwrap_or(0),
                message: e.message().trim().replace('\n', " "),
            })
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let inner = e.into_inner();
        ScenarioError::Schema {
            file: file.to_path_buf(),
            line: inner.span().map(|s| line_of(text, s.start)).unwrap_or(0),
            key: if key == "." {
                "(top level)".into()
            } else {
                key
            },
            message: inner.message().trim().replace('\n', " "),
        }
    })
}

/// Range checks with messages that name the key, the value and what is allowed.
struct Check<'a> {
    file: &'a Path,
}

impl Check<'_> {
    fn err(&self, key: &str, value: impl std::fmt::Display, allowed: &str) -> ScenarioError {
        ScenarioError::invalid(self.file, key, value, allowed)
    }
    /// An unknown choice for a string-valued key (`kind`, `mass`, `method`, ...).
    fn unknown(&self, key: &str, value: &str, allowed: &str) -> ScenarioError {
        // (`{:?}`: quoted, with newlines and quotes escaped, so the message stays one line)
        self.err(key, format!("{value:?}"), allowed)
    }
    fn positive(&self, key: &str, v: f64, unit: &str) -> Result<f64, ScenarioError> {
        if !(v.is_finite() && v > 0.0) {
            Err(self.err(key, v, &format!("must be a finite number > 0 ({unit})")))
        } else {
            self.magnitude(key, v, "> 0", unit)
        }
    }
    fn non_negative(&self, key: &str, v: f64, unit: &str) -> Result<f64, ScenarioError> {
        if !(v.is_finite() && v >= 0.0) {
            Err(self.err(key, v, &format!("must be a finite number >= 0 ({unit})")))
        } else {
            self.magnitude(key, v, ">= 0", unit)
        }
    }
    fn finite(&self, key: &str, v: f64, unit: &str) -> Result<f64, ScenarioError> {
        if !v.is_finite() {
            Err(self.err(key, v, &format!("must be a finite number ({unit})")))
        } else {
            self.magnitude(key, v, "(0 allowed)", unit)
        }
    }
    /// The magnitude window of [`bounds`] (subnormal and absurd values refused).
    fn magnitude(&self, key: &str, v: f64, sign: &str, unit: &str) -> Result<f64, ScenarioError> {
        match bounds::magnitude_problem(v) {
            None => Ok(v),
            Some(why) => Err(self.err(
                key,
                format!("{v:e}"),
                &format!("must be a finite number {sign} {why} ({unit})"),
            )),
        }
    }
    fn unused(&self, key: &str, v: Option<f64>, why: &str) -> Result<(), ScenarioError> {
        match v {
            Some(v) => Err(self.err(key, v, why)),
            None => Ok(()),
        }
    }
}

fn section(c: &Check, i: usize, s: &SectionFile) -> Result<Section, ScenarioError> {
    let k = |name: &str| format!("string.sections[{i}].{name}");
    let length_m = c.positive(&k("length_m"), s.length_m, "m")?;
    let area_m2 = match (s.area_m2, s.outer_diameter_m, s.inner_diameter_m) {
        (Some(a), None, None) => c.positive(&k("area_m2"), a, "m²")?,
        (Some(a), Some(_), _) | (Some(a), None, Some(_)) => {
            return Err(c.err(
                &k("area_m2"),
                a,
                "give either area_m2 or outer_diameter_m (with inner_diameter_m), not both",
            ))
        }
        (None, Some(d_o), d_i) => {
            let d_o = c.positive(&k("outer_diameter_m"), d_o, "m")?;
            let d_i = c.non_negative(&k("inner_diameter_m"), d_i.unwrap_or(0.0), "m")?;
            if d_i >= d_o {
                return Err(c.err(
                    &k("inner_diameter_m"),
                    d_i,
                    &format!("must be smaller than outer_diameter_m = {d_o}"),
                ));
            }
            std::f64::consts::PI / 4.0 * (d_o * d_o - d_i * d_i)
        }
        (None, None, Some(d_i)) => {
            return Err(c.err(
                &k("inner_diameter_m"),
                d_i,
                "needs outer_diameter_m as well (or give area_m2 instead)",
            ))
        }
        (None, None, None) => {
            return Err(c.err(
                &k("area_m2"),
                "(missing)",
                "give area_m2 or outer_diameter_m (and optionally inner_diameter_m)",
            ))
        }
    };
    let sec = Section {
        length_m,
        area_m2,
        density_kg_m3: c.positive(&k("density_kg_m3"), s.density_kg_m3, "kg/m³")?,
        youngs_modulus_pa: c.positive(&k("youngs_modulus_pa"), s.youngs_modulus_pa, "Pa")?,
    };
    // Derived quantities must be finite and non-zero too (e.g. a diameter of 1e308 m is
    // finite, but its area overflows).
    let derived = [
        ("area", sec.area_m2),
        ("mass", sec.mass_kg()),
        ("axial stiffness E S", sec.axial_stiffness_n()),
        ("wave speed", sec.wave_speed_m_s()),
    ];
    for (what, v) in derived {
        if !(v.is_finite() && v > 0.0 && v < 1e100) {
            let key = if s.area_m2.is_some() {
                "area_m2"
            } else {
                "outer_diameter_m"
            };
            return Err(c.err(
                &k(key),
                s.area_m2.or(s.outer_diameter_m).unwrap_or(f64::NAN),
                &format!("gives a section {what} of {v:e}, outside the representable range (0, 1e100): use physical values in SI units"),
            ));
        }
    }
    Ok(sec)
}

fn validate(raw: ScenarioFile, text: &str, file: &Path) -> Result<Scenario, ScenarioError> {
    let c = Check { file };
    let (string, n_sections) = drill_string(&c, &raw.string)?;
    let yield_strength_pa = yield_strengths(&c, &raw.string)?;
    let length = string.length_m();
    let mesh = mesh_choice(&c, &raw.mesh, n_sections, length)?;
    let (top, feed_force_n) = top_boundary(&c, &raw.top)?;
    let contact = bottom_contact(&c, &raw.bottom, raw.contact.as_ref())?;
    let damping = damping(&c, &raw.damping)?;
    let integration = integration(&c, &raw.integration)?;
    let blow_energy_j = hammer(&c, raw.hammer.as_ref())?;
    let output = output(&c, &raw.output, length)?;

    let mut input_files = vec![file.to_path_buf()];
    input_files.extend(raw.excitation.input_files(file));
    let excitation = raw.excitation.build(&SpecContext {
        file,
        key_prefix: "excitation",
    })?;
    let blow_timing = match &raw.blow_timing {
        Some(b) => Some(b.validate(file, &excitation, contact.as_ref().map(|c| c.period_s))?),
        None => None,
    };
    let name = raw.name.clone().unwrap_or_else(|| {
        file.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".into())
    });
    let scenario = Scenario {
        name,
        file: file.to_path_buf(),
        text: text.to_string(),
        string,
        mesh,
        top,
        feed_force_n,
        damping,
        excitation,
        integration,
        output,
        contact,
        input_files,
        blow_energy_j,
        blow_timing,
        yield_strength_pa,
    };
    check_automatic_mesh(&scenario, file)?;
    Ok(scenario)
}

/// The automatic mesh gets the limit of explicit meshes, checked before it is built.
fn check_automatic_mesh(scenario: &Scenario, file: &Path) -> Result<(), ScenarioError> {
    if scenario.mesh.resolution.is_none() {
        let n = bounds::automatic_mesh_elements(scenario);
        if n.is_nan() || n > MAX_ELEMENTS as f64 {
            return Err(ScenarioError::invalid(
                file,
                "mesh",
                "(automatic)",
                format!(
                    "the automatic mesh would have {n:.3e} elements (string {:.4e} m, highest frequency of interest {:.4e} Hz), more than {MAX_ELEMENTS}; set mesh.elements or mesh.element_size_m, or a lower integration.max_frequency_hz",
                    scenario.string.length_m(),
                    crate::discretisation::scenario_max_frequency_hz(scenario)
                ),
            ));
        }
    }
    Ok(())
}

/// `[string]`: the sections, and their count.
fn drill_string(c: &Check, raw: &file::StringFile) -> Result<(DrillString, usize), ScenarioError> {
    if raw.sections.is_empty() {
        return Err(c.err(
            "string.sections",
            "[]",
            "at least one [[string.sections]] table is required",
        ));
    }
    let sections = raw
        .sections
        .iter()
        .enumerate()
        .map(|(i, s)| section(c, i, s))
        .collect::<Result<Vec<_>, _>>()?;
    let n_sections = sections.len();
    let string = DrillString::new(sections)
        .ok_or_else(|| c.err("string.sections", "[]", "at least one section is required"))?;
    Ok((string, n_sections))
}

/// `string.sections[i].yield_strength_pa` (optional, finite and > 0).
fn yield_strengths(c: &Check, raw: &file::StringFile) -> Result<Vec<Option<f64>>, ScenarioError> {
    raw.sections
        .iter()
        .enumerate()
        .map(|(i, s)| {
            s.yield_strength_pa
                .map(|y| c.positive(&format!("string.sections[{i}].yield_strength_pa"), y, "Pa"))
                .transpose()
        })
        .collect()
}

/// `[mesh]`.
fn mesh_choice(
    c: &Check,
    m: &file::MeshFile,
    n_sections: usize,
    length: f64,
) -> Result<MeshChoice, ScenarioError> {
    let resolution = match (m.elements, m.element_size_m) {
        (Some(_), Some(h)) => {
            return Err(c.err(
                "mesh.element_size_m",
                h,
                "give either mesh.elements or mesh.element_size_m, not both",
            ))
        }
        (Some(n), None) => {
            if n < n_sections as i64 || n < 1 {
                return Err(c.err(
                    "mesh.elements",
                    n,
                    &format!(
                        "must be an integer >= 1 and >= the number of sections ({n_sections})"
                    ),
                ));
            }
            if n > MAX_ELEMENTS as i64 {
                return Err(c.err("mesh.elements", n, &format!("must be <= {MAX_ELEMENTS}")));
            }
            Some(MeshResolution::Elements(n as usize))
        }
        (None, Some(h)) => {
            let h = c.positive("mesh.element_size_m", h, "m")?;
            if length / h > MAX_ELEMENTS as f64 {
                return Err(c.err(
                    "mesh.element_size_m",
                    h,
                    &format!(
                        "gives more than {MAX_ELEMENTS} elements on {length} m; use a larger size"
                    ),
                ));
            }
            Some(MeshResolution::ElementSize(h))
        }
        (None, None) => None,
    };
    let mass = match m.mass.as_deref() {
        None => None,
        Some("consistent") => Some(MassMatrix::Consistent),
        Some("lumped") => Some(MassMatrix::Lumped),
        Some("mixed") => Some(MassMatrix::Mixed),
        Some(other) => {
            return Err(c.unknown(
                "mesh.mass",
                other,
                "must be \"consistent\", \"lumped\" or \"mixed\"",
            ))
        }
    };
    Ok(MeshChoice { resolution, mass })
}

/// `[top]`: the boundary and the feed force in N.
fn top_boundary(c: &Check, t: &file::TopFile) -> Result<(TopBoundary, f64), ScenarioError> {
    let top = match t.kind.as_str() {
        "free" => {
            c.unused(
                "top.stiffness_n_m",
                t.stiffness_n_m,
                "only allowed with top.kind = \"spring\"",
            )?;
            c.unused(
                "top.damping_n_s_m",
                t.damping_n_s_m,
                "only allowed with top.kind = \"spring\"",
            )?;
            TopBoundary::Free
        }
        "fixed" => {
            c.unused(
                "top.stiffness_n_m",
                t.stiffness_n_m,
                "only allowed with top.kind = \"spring\"",
            )?;
            c.unused(
                "top.damping_n_s_m",
                t.damping_n_s_m,
                "only allowed with top.kind = \"spring\"",
            )?;
            c.unused(
                "top.feed_force_n",
                t.feed_force_n,
                "a fixed top takes no feed force; use kind = \"free\" or \"spring\"",
            )?;
            TopBoundary::Fixed
        }
        "spring" => TopBoundary::Spring {
            stiffness_n_m: c.positive(
                "top.stiffness_n_m",
                t.stiffness_n_m.ok_or_else(|| {
                    c.err(
                        "top.stiffness_n_m",
                        "(missing)",
                        "required with top.kind = \"spring\" (N/m, > 0)",
                    )
                })?,
                "N/m",
            )?,
            damping_n_s_m: c.non_negative(
                "top.damping_n_s_m",
                t.damping_n_s_m.unwrap_or(0.0),
                "N s/m",
            )?,
        },
        other => {
            return Err(c.unknown(
                "top.kind",
                other,
                "must be \"free\", \"fixed\" or \"spring\"",
            ))
        }
    };
    let feed_force_n = c.finite("top.feed_force_n", t.feed_force_n.unwrap_or(0.0), "N")?;
    Ok((top, feed_force_n))
}

/// `[bottom]` with `[contact]`: the contact model (issue 6), `None` for a free bottom.
fn bottom_contact(
    c: &Check,
    b: &file::BottomFile,
    contact: Option<&file::ContactFile>,
) -> Result<Option<crate::contact::ContactSpec>, ScenarioError> {
    match b.kind.as_str() {
        "free" => {
            if contact.is_some() {
                return Err(c.err(
                    "contact",
                    "(table)",
                    "only allowed with bottom.kind = \"contact\"",
                ));
            }
            Ok(None)
        }
        "contact" => {
            let cf = contact.ok_or_else(|| {
                c.err(
                    "contact",
                    "(missing)",
                    "a [contact] table is required with bottom.kind = \"contact\"",
                )
            })?;
            Ok(Some(contact_spec(c, cf)?))
        }
        other => Err(c.unknown(
            "bottom.kind",
            other,
            "must be \"free\" (loaded by the excitation) or \"contact\"",
        )),
    }
}

/// `[damping]`.
fn damping(c: &Check, d: &file::DampingFile) -> Result<Damping, ScenarioError> {
    let only = |keys: &[(&str, Option<f64>)], kind: &str| -> Result<(), ScenarioError> {
        for (k, v) in keys {
            c.unused(
                &format!("damping.{k}"),
                *v,
                &format!("not used with damping.kind = \"{kind}\""),
            )?;
        }
        Ok(())
    };
    let required = |key: &str, v: Option<f64>, kind: &str| -> Result<f64, ScenarioError> {
        v.ok_or_else(|| {
            c.err(
                &format!("damping.{key}"),
                "(missing)",
                &format!("required with damping.kind = \"{kind}\""),
            )
        })
    };
    let damping = match d.kind.as_str() {
        "none" => {
            only(
                &[
                    ("ratio", d.ratio),
                    ("alpha_per_s", d.alpha_per_s),
                    ("beta_s", d.beta_s),
                    ("c_n_s_m2", d.c_n_s_m2),
                ],
                "none",
            )?;
            Damping::None
        }
        "modal" => {
            only(
                &[
                    ("alpha_per_s", d.alpha_per_s),
                    ("beta_s", d.beta_s),
                    ("c_n_s_m2", d.c_n_s_m2),
                ],
                "modal",
            )?;
            let r = required("ratio", d.ratio, "modal")?;
            if !(r.is_finite() && (0.0..1.0).contains(&r)) {
                return Err(c.err(
                    "damping.ratio",
                    r,
                    "must be a finite number in [0, 1) (fraction of critical)",
                ));
            }
            c.magnitude("damping.ratio", r, "in [0, 1)", "fraction of critical")?;
            Damping::Modal { ratio: r }
        }
        "rayleigh" => {
            only(&[("ratio", d.ratio), ("c_n_s_m2", d.c_n_s_m2)], "rayleigh")?;
            Damping::Rayleigh {
                alpha_per_s: c.non_negative(
                    "damping.alpha_per_s",
                    d.alpha_per_s.unwrap_or(0.0),
                    "1/s",
                )?,
                beta_s: c.non_negative("damping.beta_s", d.beta_s.unwrap_or(0.0), "s")?,
            }
        }
        "viscous" => {
            only(
                &[
                    ("ratio", d.ratio),
                    ("alpha_per_s", d.alpha_per_s),
                    ("beta_s", d.beta_s),
                ],
                "viscous",
            )?;
            Damping::Viscous {
                c_n_s_m2: c.non_negative(
                    "damping.c_n_s_m2",
                    required("c_n_s_m2", d.c_n_s_m2, "viscous")?,
                    "N s/m²",
                )?,
            }
        }
        other => {
            return Err(c.unknown(
                "damping.kind",
                other,
                "must be \"modal\", \"rayleigh\", \"viscous\" or \"none\"",
            ))
        }
    };
    Ok(damping)
}

/// An optional value that must be > 0 when given.
fn opt_positive(
    c: &Check,
    key: &str,
    v: Option<f64>,
    unit: &str,
) -> Result<Option<f64>, ScenarioError> {
    v.map(|v| c.positive(key, v, unit)).transpose()
}

/// `[integration]`.
fn integration(
    c: &Check,
    ig: &file::IntegrationFile,
) -> Result<IntegrationSettings, ScenarioError> {
    let method = integration_method(c, ig)?;
    let integration = IntegrationSettings {
        method,
        dt_s: opt_positive(c, "integration.dt_s", ig.dt_s, "s")?,
        duration_s: opt_positive(c, "integration.duration_s", ig.duration_s, "s")?,
        max_frequency_hz: opt_positive(
            c,
            "integration.max_frequency_hz",
            ig.max_frequency_hz,
            "Hz",
        )?,
        frequency_error_target: opt_positive(
            c,
            "integration.frequency_error_target",
            ig.frequency_error_target,
            "dimensionless",
        )?,
    };
    if let (Some(dt), Some(d)) = (integration.dt_s, integration.duration_s) {
        if d < dt {
            return Err(c.err(
                "integration.duration_s",
                d,
                &format!("must be >= integration.dt_s = {dt}"),
            ));
        }
    }
    Ok(integration)
}

/// `integration.method` with its parameters (`beta`, `gamma`, `rho_infinity`).
fn integration_method(
    c: &Check,
    ig: &file::IntegrationFile,
) -> Result<MethodChoice, ScenarioError> {
    let method_name = ig.method.as_deref().unwrap_or("average_acceleration");
    let newmark_only = |key: &str, v: Option<f64>| {
        c.unused(
            &format!("integration.{key}"),
            v,
            "only allowed with integration.method = \"newmark\"",
        )
    };
    let method = match method_name {
        "average_acceleration" | "linear_acceleration" | "fox_goodwin" | "central_difference"
        | "generalized_alpha" | "exact" => {
            newmark_only("beta", ig.beta)?;
            newmark_only("gamma", ig.gamma)?;
            if method_name != "generalized_alpha" {
                c.unused("integration.rho_infinity", ig.rho_infinity, "only allowed with integration.method = \"generalized_alpha\"")?;
            }
            match method_name {
                "average_acceleration" => MethodChoice::AverageAcceleration,
                "linear_acceleration" => MethodChoice::LinearAcceleration,
                "fox_goodwin" => MethodChoice::FoxGoodwin,
                "central_difference" => MethodChoice::CentralDifference,
                "exact" => MethodChoice::Exact,
                _ => {
                    let r = ig.rho_infinity.unwrap_or(0.9);
                    if !(r.is_finite() && (0.0..=1.0).contains(&r)) {
                        return Err(c.err("integration.rho_infinity", r, "must be in [0, 1]"));
                    }
                    c.magnitude("integration.rho_infinity", r, "in [0, 1]", "dimensionless")?;
                    MethodChoice::GeneralizedAlpha { rho_infinity: r }
                }
            }
        }
        "newmark" => {
            c.unused("integration.rho_infinity", ig.rho_infinity, "only allowed with integration.method = \"generalized_alpha\"")?;
            let beta = ig.beta.ok_or_else(|| c.err("integration.beta", "(missing)", "required with integration.method = \"newmark\""))?;
            let gamma = ig.gamma.unwrap_or(0.5);
            if !(gamma.is_finite() && gamma >= 0.5) {
                return Err(c.err("integration.gamma", gamma, "must be >= 0.5 (gamma < 1/2 amplifies every mode)"));
            }
            if !(beta.is_finite() && beta > 0.0 && beta <= 1.0) {
                return Err(c.err("integration.beta", beta, "must be in (0, 1] (beta = 0 is method = \"central_difference\")"));
            }
            c.magnitude("integration.beta", beta, "in (0, 1]", "dimensionless")?;
            MethodChoice::Newmark { beta, gamma }
        }
        other => {
            return Err(c.unknown("integration.method", other, "must be \"average_acceleration\", \"linear_acceleration\", \"fox_goodwin\", \"newmark\", \"generalized_alpha\", \"central_difference\" or \"exact\""))
        }
    };
    Ok(method)
}

/// `[hammer]`: the blow energy in J, `None` when the table is absent.
fn hammer(c: &Check, h: Option<&file::HammerFile>) -> Result<Option<f64>, ScenarioError> {
    let Some(h) = h else {
        return Ok(None);
    };
    match (h.blow_energy_j, h.piston_mass_kg, h.impact_velocity_m_s) {
        (Some(e), None, None) => Ok(Some(c.positive("hammer.blow_energy_j", e, "J")?)),
        (None, Some(m), Some(v)) => {
            let m = c.positive("hammer.piston_mass_kg", m, "kg")?;
            let v = c.positive("hammer.impact_velocity_m_s", v, "m/s")?;
            Ok(Some(0.5 * m * v * v))
        }
        _ => Err(c.err(
            "hammer",
            "(table)",
            "either blow_energy_j, or piston_mass_kg with impact_velocity_m_s (J, kg, m/s)",
        )),
    }
}

/// `[output]`.
fn output(c: &Check, o: &file::OutputFile, length: f64) -> Result<OutputSettings, ScenarioError> {
    let mut probes = Vec::with_capacity(o.probes.len());
    for (i, p) in o.probes.iter().enumerate() {
        let p = probe(c, i, p, length)?;
        if probes.iter().any(|q: &Probe| q.name == p.name) {
            return Err(c.err(
                &format!("output.probes[{i}].name"),
                format!("{:?}", p.name),
                "probe names must be unique",
            ));
        }
        probes.push(p);
    }
    Ok(OutputSettings {
        path: o.path.as_ref().map(PathBuf::from),
        csv: o.csv.as_ref().map(PathBuf::from),
        sample_rate_hz: opt_positive(c, "output.sample_rate_hz", o.sample_rate_hz, "Hz")?,
        field_rate_hz: opt_positive(c, "output.field_rate_hz", o.field_rate_hz, "Hz")?,
        probes,
    })
}

/// `output.probes[i]` on a string of `length` m.
fn probe(c: &Check, i: usize, p: &file::ProbeFile, length: f64) -> Result<Probe, ScenarioError> {
    let key = |k: &str| format!("output.probes[{i}].{k}");
    let depth_m = match (p.depth_m, p.depth_fraction) {
        (Some(d), None) => {
            if !(d.is_finite() && (0.0..=length).contains(&d)) {
                return Err(c.err(
                    &key("depth_m"),
                    d,
                    &format!("must lie on the string, 0 <= depth_m <= {length} m"),
                ));
            }
            d
        }
        (None, Some(f)) => {
            if !(f.is_finite() && (0.0..=1.0).contains(&f)) {
                return Err(c.err(
                    &key("depth_fraction"),
                    f,
                    "must be in [0, 1] (fraction of the string length)",
                ));
            }
            f * length
        }
        (Some(d), Some(_)) => {
            return Err(c.err(
                &key("depth_m"),
                d,
                "give depth_m or depth_fraction, not both",
            ))
        }
        (None, None) => {
            return Err(c.err(
                &key("depth_m"),
                "(missing)",
                "give depth_m or depth_fraction",
            ))
        }
    };
    let name = p.name.clone().unwrap_or_else(|| format!("x{depth_m:.2}m"));
    Ok(Probe { name, depth_m })
}

// --- contact model (issue 6) ---
fn contact_body(
    c: &Check,
    key: &str,
    b: &file::ContactBodyFile,
) -> Result<crate::contact::BodySpec, ScenarioError> {
    use crate::contact::BodySpec;
    let k = |name: &str| format!("{key}.{name}");
    let need = |name: &str, v: Option<f64>, kind: &str| {
        v.ok_or_else(|| {
            c.err(
                &k(name),
                "(missing)",
                &format!("required with {key}.kind = \"{kind}\""),
            )
        })
    };
    match b.kind.as_str() {
        "rigid" => {
            let why = &format!("not used with {key}.kind = \"rigid\"");
            c.unused(&k("length_m"), b.length_m, why)?;
            c.unused(&k("area_m2"), b.area_m2, why)?;
            c.unused(&k("density_kg_m3"), b.density_kg_m3, why)?;
            c.unused(&k("youngs_modulus_pa"), b.youngs_modulus_pa, why)?;
            c.unused(&k("elements"), b.elements.map(|n| n as f64), why)?;
            Ok(BodySpec::Rigid {
                mass_kg: need("mass_kg", b.mass_kg, "rigid")?,
            })
        }
        "rod" => {
            c.unused(
                &k("mass_kg"),
                b.mass_kg,
                &format!("not used with {key}.kind = \"rod\" (the mass is rho A L)"),
            )?;
            let elements = match b.elements {
                None => None,
                Some(n) if (1..=100_000).contains(&n) => Some(n as usize),
                Some(n) => {
                    return Err(c.err(&k("elements"), n, "must be an integer in 1..=100000"))
                }
            };
            Ok(BodySpec::Rod {
                length_m: need("length_m", b.length_m, "rod")?,
                area_m2: need("area_m2", b.area_m2, "rod")?,
                density_kg_m3: need("density_kg_m3", b.density_kg_m3, "rod")?,
                youngs_modulus_pa: need("youngs_modulus_pa", b.youngs_modulus_pa, "rod")?,
                elements,
            })
        }
        other => Err(c.unknown(&k("kind"), other, "must be \"rigid\" or \"rod\"")),
    }
}

/// `[contact]` into the validated [`crate::contact::ContactSpec`].
fn contact_spec(
    c: &Check,
    f: &file::ContactFile,
) -> Result<crate::contact::ContactSpec, ScenarioError> {
    use crate::contact::{ContactError, ContactLaw, ContactSpec, RockLaw, StringLoad};
    let law = |l: &file::ContactLawFile| ContactLaw {
        stiffness_n_m: l.stiffness_n_m.unwrap_or(0.0),
        derived: l.stiffness_n_m.is_none(),
        gap_m: l.gap_m.unwrap_or(0.0),
        damping_n_s_m: l.damping_n_s_m.unwrap_or(0.0),
    };
    let mode = f.string_load.as_deref().unwrap_or("contact");
    let unused = |key: &str, present: bool, why: &str| {
        if present {
            Err(c.err(key, "(table)", why))
        } else {
            Ok(())
        }
    };
    let required = |key: &str, why: &str| c.err(key, "(missing)", why);
    if mode != "striker" {
        unused(
            "contact.piston_string",
            f.piston_string.is_some(),
            "only used with contact.string_load = \"striker\"; remove the table",
        )?;
    }
    let string_load = match mode {
        "contact" => StringLoad::Contact(law(f.bit_string.as_ref().ok_or_else(|| {
            required("contact.bit_string", "a [contact.bit_string] table is required with contact.string_load = \"contact\" (the default)")
        })?)),
        "net_force" => {
            unused("contact.bit_string", f.bit_string.is_some(), "not used with contact.string_load = \"net_force\" (the string carries max(F_b - F_a, 0)); remove the table")?;
            StringLoad::NetForce
        }
        "striker" => {
            let why = "not used with contact.string_load = \"striker\" (the piston strikes the string directly: no bit, no rock); remove the table";
            unused("contact.bit", f.bit.is_some(), why)?;
            unused("contact.piston_bit", f.piston_bit.is_some(), why)?;
            unused("contact.bit_string", f.bit_string.is_some(), why)?;
            unused("contact.rock", f.rock.is_some(), why)?;
            StringLoad::Striker(law(f.piston_string.as_ref().ok_or_else(|| {
                required("contact.piston_string", "a [contact.piston_string] table is required with contact.string_load = \"striker\"")
            })?))
        }
        other => {
            return Err(c.unknown(
                "contact.string_load",
                other,
                "must be \"contact\" (through the bit-string contact), \"net_force\" (the paper's max(F_b - F_a, 0)) or \"striker\" (the piston strikes the string directly)",
            ))
        }
    };
    let piston = contact_body(c, "contact.piston", &f.piston)?;
    let spec = if let StringLoad::Striker(l) = string_load {
        // bit, piston-bit and rock are not used by the striker (crate::contact::StringLoad)
        ContactSpec {
            piston,
            bit: piston,
            piston_bit: l,
            string_load,
            rock: RockLaw {
                loading_stiffness_n_m: 1.0,
                unloading_stiffness_n_m: 1.0,
                gap_m: 0.0,
            },
            impact_velocity_m_s: f.impact_velocity_m_s,
            period_s: f.period_s.unwrap_or(0.05),
        }
    } else {
        let bit = f
            .bit
            .as_ref()
            .ok_or_else(|| required("contact.bit", "a [contact.bit] table is required"))?;
        let pb = f.piston_bit.as_ref().ok_or_else(|| {
            required(
                "contact.piston_bit",
                "a [contact.piston_bit] table is required",
            )
        })?;
        let rock = f
            .rock
            .as_ref()
            .ok_or_else(|| required("contact.rock", "a [contact.rock] table is required"))?;
        ContactSpec {
            piston,
            bit: contact_body(c, "contact.bit", bit)?,
            piston_bit: law(pb),
            string_load,
            rock: RockLaw {
                loading_stiffness_n_m: rock.loading_stiffness_n_m,
                unloading_stiffness_n_m: rock.unloading_stiffness_n_m,
                gap_m: rock.gap_m.unwrap_or(0.0),
            },
            impact_velocity_m_s: f.impact_velocity_m_s,
            period_s: f.period_s.unwrap_or(0.05),
        }
    };
    spec.validate().map_err(|e| match e {
        ContactError::Invalid {
            key,
            value,
            allowed,
        } => c.err(&key, value, &allowed),
        other => c.err("contact", "(table)", &other.to_string()),
    })?;
    Ok(spec)
}
// --- end contact model ---
