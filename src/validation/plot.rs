//! Small SVG plots (plotters) for the validation report, and the shared pieces of every dthsim
//! figure: tidy tick labels ([`tick_label`]), log axes with decade grid lines only
//! ([`log_ticks`]), colour maps ([`sequential`], [`diverging`]) and a colour bar
//! ([`draw_colour_bar`]). Nothing here computes physics; the caller passes SI values already
//! scaled to the unit it names on the axis.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve.
pub struct Curve<'a> {
    /// Legend label (an empty label is left out of the legend and not labelled directly).
    pub label: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Colour index into a fixed palette.
    pub colour: usize,
    /// Dashed (drawn as points) instead of a line.
    pub dashed: bool,
}

/// Ten distinct colours (the first six are the original palette: index 5 is grey).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(90, 90, 90),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
];

/// Colour `index` of the palette (wraps after ten).
pub fn palette(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// How the curves are named on a [`line_plot_with`] figure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Legend {
    /// A legend box in the upper right corner (the labelled curves only).
    UpperRight,
    /// A legend box in the lower left corner.
    LowerLeft,
    /// Each labelled curve named in its colour next to its first point; no box.
    Direct,
}

/// Options of [`line_plot_with`].
#[derive(Clone, Copy, Debug)]
pub struct PlotOptions {
    /// Logarithmic y axis (grid lines at decades, labels like `1e8` or `100`).
    pub y_log: bool,
    /// Where the curve names go.
    pub legend: Legend,
}

/// A tick label without float noise: `20`, `0.3`, `1500`, `1e8`, `2.5e-4`. Integers up to
/// 99 999 are written in full; beyond that, or below 1e-3, in `1e8` notation with at most
/// three significant digits.
pub fn tick_label(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        // at most 4 significant digits, trailing zeros removed
        let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.digits$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        return if s == "-0" { "0".into() } else { s };
    }
    let e = a.log10().floor() as i32;
    let m = v / 10f64.powi(e);
    let ms = format!("{m:.2}");
    let ms = ms.trim_end_matches('0').trim_end_matches('.');
    if ms == "1" {
        format!("1e{e}")
    } else if ms == "-1" {
        format!("-1e{e}")
    } else {
        format!("{ms}e{e}")
    }
}

/// Tick values of a log axis over `[lo, hi]` (both > 0): `(labelled, light)`. The labelled
/// ticks are the decades inside the range; when fewer than three decades fall inside, 2 and 5
/// times each decade are labelled as well (and there are no light ticks). The light (unlabelled grid) ticks are 2 and 5 times
/// each decade, or none when the range spans more than six decades (no grey band). At most
/// 2 x 61 values whatever the range (the exponents are clamped to -300..=300).
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let e0 = (lo.log10().floor() as i32).max(-300);
    let e1 = (hi.log10().ceil() as i32).min(300);
    // at most 60 decades labelled: above that, every k-th decade
    let stride = ((e1 - e0) / 60 + 1) as usize;
    let inside = |v: f64| v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12);
    let decades: Vec<f64> = (e0..=e1)
        .step_by(stride)
        .map(|e| 10f64.powi(e))
        .filter(|&v| inside(v))
        .collect();
    let mids: Vec<f64> = (e0..=e1)
        .flat_map(|e| [2.0, 5.0].map(|m| m * 10f64.powi(e)))
        .filter(|&v| inside(v))
        .collect();
    if decades.len() < 3 {
        let mut all: Vec<f64> = decades.into_iter().chain(mids).collect();
        all.sort_by(f64::total_cmp);
        (all, Vec::new())
    } else if e1 - e0 > 6 {
        (decades, Vec::new())
    } else {
        (decades, mids)
    }
}

/// A perceptually ordered sequential colour map (viridis, piecewise linear through nine of its
/// colours) at `t` in `[0, 1]` (clamped).
pub fn sequential(t: f64) -> RGBColor {
    const V: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    interpolate(&V, t)
}

/// A diverging colour map at `t` in `[-1, 1]` (clamped): -1 blue (compression), 0 white,
/// +1 red (tension).
pub fn diverging(t: f64) -> RGBColor {
    const D: [(f64, f64, f64); 5] = [
        (33.0, 102.0, 172.0),
        (146.0, 197.0, 222.0),
        (247.0, 247.0, 247.0),
        (244.0, 165.0, 130.0),
        (178.0, 24.0, 43.0),
    ];
    interpolate(&D, 0.5 * (t + 1.0))
}

fn interpolate(stops: &[(f64, f64, f64)], t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (stops.len() - 1) as f64;
    let k = (s.floor() as usize).min(stops.len() - 2);
    let w = s - k as f64;
    let (a, b) = (stops[k], stops[k + 1]);
    let mix = |p: f64, q: f64| (p + w * (q - p)).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Draws a vertical colour bar into `area`: values `lo..hi` (in the unit of `label`) bottom to
/// top, coloured by `colour(t)` with `t` in `[0, 1]` along the bar (log-spaced when `log`),
/// ticks from [`log_ticks`] or plotters' linear ticks, labels on the right.
pub fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
    log: bool,
    colour: &dyn Fn(f64) -> RGBColor,
    label: &str,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot draw colour bar: {e}");
    let hi = if hi > lo { hi } else { lo + 1.0 };
    const STEPS: usize = 256;
    let mut b = ChartBuilder::on(area);
    b.margin_top(40)
        .margin_bottom(55)
        .margin_left(5)
        .margin_right(5)
        .set_label_area_size(LabelAreaPosition::Right, 75);
    let fmt = |v: &f64| tick_label(*v);
    macro_rules! bar {
        ($chart:expr, $pos:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .disable_y_mesh()
                .disable_x_axis()
                .y_desc(label)
                .y_label_formatter(&fmt)
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .draw()
                .map_err(|e| err(&e))?;
            chart
                .draw_series((0..STEPS).map(|k| {
                    let t0 = k as f64 / STEPS as f64;
                    let t1 = (k + 1) as f64 / STEPS as f64;
                    Rectangle::new(
                        [(0.0, $pos(t0)), (1.0, $pos(t1))],
                        colour(0.5 * (t0 + t1)).filled(),
                    )
                }))
                .map_err(|e| err(&e))?;
        }};
    }
    if log && lo > 0.0 {
        let (bold, light) = log_ticks(lo, hi);
        let pos = |t: f64| lo * (hi / lo).powf(t);
        bar!(
            b.build_cartesian_2d(
                0.0..1.0,
                (lo..hi)
                    .log_scale()
                    .with_key_points(bold)
                    .with_light_points(light)
            )
            .map_err(|e| err(&e))?,
            pos
        );
    } else {
        let pos = |t: f64| lo + t * (hi - lo);
        bar!(
            b.build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(|e| err(&e))?,
            pos
        );
    }
    Ok(())
}

/// Draws `curves` into an SVG at `path` with a legend box. `y_log` uses a logarithmic y axis.
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    y_log: bool,
) -> Result<(), String> {
    line_plot_with(
        path,
        title,
        x_label,
        y_label,
        curves,
        PlotOptions {
            y_log,
            legend: Legend::UpperRight,
        },
    )
}

/// Finite data bounds of `curves` (positive y only when `y_log`), widened to a non-empty box.
fn bounds(curves: &[Curve], y_log: bool) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for c in curves {
        for &(x, y) in &c.points {
            if !x.is_finite() || !y.is_finite() || (y_log && y <= 0.0) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        (x0, x1) = (0.0, 1.0);
    }
    if y0 > y1 {
        (y0, y1) = (1.0, 10.0);
    }
    if x0 >= x1 {
        x1 = x0 + 1.0;
    }
    if y0 >= y1 {
        y1 = if y_log { y0 * 10.0 } else { y0 + 1.0 };
    }
    (x0, x1, y0, y1)
}

/// [`line_plot`] with options: log y axis with decade grid lines and tidy labels, and the
/// curve names in a box or next to the curves ([`Legend`]).
pub fn line_plot_with(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    opts: PlotOptions,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: cannot draw plot: {e}", path.display());
    let y_log = opts.y_log;
    let (x0, x1, y0, y1) = bounds(curves, y_log);
    let pad = 0.05 * (y1 - y0);
    let root = SVGBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut b = ChartBuilder::on(&root);
    b.caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80);
    let fmt = |v: &f64| tick_label(*v);
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .x_label_formatter(&fmt)
                .y_label_formatter(&fmt)
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| err(&e))?;
            for c in curves {
                let colour = palette(c.colour);
                let pts: Vec<(f64, f64)> = c
                    .points
                    .iter()
                    .copied()
                    .filter(|(x, y)| x.is_finite() && y.is_finite() && (!y_log || *y > 0.0))
                    .collect();
                let first = pts.first().copied();
                let boxed = opts.legend != Legend::Direct && !c.label.is_empty();
                if c.dashed {
                    let s = chart
                        .draw_series(pts.into_iter().map(|p| Circle::new(p, 2, colour.filled())))
                        .map_err(|e| err(&e))?;
                    if boxed {
                        s.label(c.label)
                            .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.filled()));
                    }
                } else {
                    let s = chart
                        .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                        .map_err(|e| err(&e))?;
                    if boxed {
                        s.label(c.label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                        });
                    }
                }
                if let (Legend::Direct, Some(p), false) = (opts.legend, first, c.label.is_empty()) {
                    let style = ("sans-serif", 14).into_font().color(&colour);
                    // above the point, to its right in the left half of the plot, else to its left
                    let dx = if p.0 > 0.5 * (x0 + x1) {
                        -8 * c.label.len() as i32 - 4
                    } else {
                        4
                    };
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at(p) + Text::new(c.label.to_string(), (dx, -16), style),
                        ))
                        .map_err(|e| err(&e))?;
                }
            }
            if opts.legend != Legend::Direct && curves.iter().any(|c| !c.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .position(if opts.legend == Legend::LowerLeft {
                        SeriesLabelPosition::LowerLeft
                    } else {
                        SeriesLabelPosition::UpperRight
                    })
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|e| err(&e))?;
            }
        }};
    }
    if y_log {
        let (lo, hi) = (y0.max(1e-300) / 1.5, y1 * 1.5);
        let (bold, light) = log_ticks(lo, hi);
        draw!(b
            .build_cartesian_2d(
                x0..x1,
                (lo..hi)
                    .log_scale()
                    .with_key_points(bold)
                    .with_light_points(light)
            )
            .map_err(|e| err(&e))?);
    } else {
        draw!(b
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(|e| err(&e))?);
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// One panel of [`stem_panels`]: a name and the points `(x, y)` drawn as stems with a dot.
pub struct Panel<'a> {
    /// Name written in the panel's upper right corner.
    pub name: &'a str,
    /// Points (non-finite or, on a log axis, non-positive values are skipped).
    pub points: Vec<(f64, f64)>,
}

/// Stacked panels sharing the x axis and one y range (so they compare), each a stem plot:
/// a thin line from the bottom of the axis to each value with a dot on top (for line spectra,
/// where a line through the harmonics would suggest values between them). `y_log`: log axis
/// with decade grid lines ([`log_ticks`]). At most 12 panels.
pub fn stem_panels(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    panels: &[Panel],
    y_log: bool,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: cannot draw plot: {e}", path.display());
    if panels.is_empty() || panels.len() > 12 {
        return Err(format!(
            "{}: cannot draw plot: {} panels, 1..=12 are allowed",
            path.display(),
            panels.len()
        ));
    }
    let all: Vec<Curve> = panels
        .iter()
        .map(|p| Curve {
            label: p.name,
            points: p.points.clone(),
            colour: 0,
            dashed: false,
        })
        .collect();
    let (x0, x1, y0, y1) = bounds(&all, y_log);
    let (lo, hi) = if y_log {
        (y0 / 1.5, y1 * 1.5)
    } else {
        (y0.min(0.0), y1 + 0.05 * (y1 - y0))
    };
    let (x0, x1) = (x0 - 0.01 * (x1 - x0), x1 + 0.01 * (x1 - x0));
    let height = (170 * panels.len() as u32 + 90).min(2200);
    let root = SVGBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| err(&e))?;
    let (body, foot) = root.split_vertically(height - 90 + 45);
    let areas = body.split_evenly((panels.len(), 1));
    let fmt = |v: &f64| tick_label(*v);
    let none = |_: &f64| String::new();
    for (k, (area, p)) in areas.iter().zip(panels).enumerate() {
        let last = k + 1 == panels.len();
        let colour = palette(k);
        let mut b = ChartBuilder::on(area);
        b.margin_left(12)
            .margin_right(12)
            .margin_top(6)
            .x_label_area_size(if last { 30 } else { 0 })
            .y_label_area_size(80);
        let pts: Vec<(f64, f64)> = p
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!y_log || *y > 0.0))
            .collect();
        macro_rules! panel {
            ($chart:expr) => {{
                let mut chart = $chart;
                let mut mesh = chart.configure_mesh();
                mesh.y_label_formatter(&fmt)
                    .light_line_style(RGBColor(235, 235, 235))
                    .y_desc(y_label);
                if last {
                    mesh.x_label_formatter(&fmt);
                } else {
                    mesh.x_label_formatter(&none);
                }
                mesh.draw().map_err(|e| err(&e))?;
                chart
                    .draw_series(pts.iter().map(|&(x, y)| {
                        PathElement::new(vec![(x, lo), (x, y)], colour.stroke_width(1))
                    }))
                    .map_err(|e| err(&e))?;
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 2, colour.filled())))
                    .map_err(|e| err(&e))?;
                let style = ("sans-serif", 16).into_font().color(&colour);
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((x1, hi))
                            + Text::new(
                                p.name.to_string(),
                                (-8 * p.name.len() as i32 - 6, 6),
                                style,
                            ),
                    ))
                    .map_err(|e| err(&e))?;
            }};
        }
        if y_log {
            let (bold, light) = log_ticks(lo, hi);
            panel!(b
                .build_cartesian_2d(
                    x0..x1,
                    (lo..hi)
                        .log_scale()
                        .with_key_points(bold)
                        .with_light_points(light)
                )
                .map_err(|e| err(&e))?);
        } else {
            panel!(b.build_cartesian_2d(x0..x1, lo..hi).map_err(|e| err(&e))?);
        }
    }
    foot.draw(&Text::new(
        x_label.to_string(),
        (450 - 4 * x_label.len() as i32, 10),
        ("sans-serif", 14),
    ))
    .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_no_float_noise() {
        assert_eq!(tick_label(100000000.0), "1e8");
        assert_eq!(tick_label(2.5e-4), "2.5e-4");
        assert_eq!(tick_label(200.0), "200");
        assert_eq!(tick_label(0.3), "0.3");
        assert_eq!(tick_label(1500.0), "1500");
        assert_eq!(tick_label(-20.0), "-20");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(3.0e9), "3e9");
    }

    #[test]
    fn log_ticks_are_decades_without_a_band() {
        // three decades inside: decades labelled, 2 and 5 times them light
        let (bold, light) = log_ticks(0.5, 2e3);
        assert_eq!(bold, vec![1.0, 10.0, 100.0, 1000.0]);
        assert_eq!(light, vec![0.5, 2.0, 5.0, 20.0, 50.0, 200.0, 500.0, 2000.0]);
        // under three decades inside: 1-2-5 labelled, nothing light
        let (bold, light) = log_ticks(90.0, 2200.0);
        assert_eq!(bold, vec![100.0, 200.0, 500.0, 1000.0, 2000.0]);
        assert!(light.is_empty());
        let (bold, light) = log_ticks(150.0, 900.0);
        assert_eq!(bold, vec![200.0, 500.0]);
        assert!(light.is_empty());
        // wide range: decades only, each value once
        let (bold, light) = log_ticks(1e-3, 1e9);
        assert_eq!(bold.len(), 13);
        assert!(light.is_empty());
        // bounded for any input
        let (bold, _) = log_ticks(1e-300, 1e300);
        assert!(bold.len() <= 61);
        assert!(log_ticks(-1.0, 1.0).0.is_empty());
    }

    #[test]
    fn colour_maps_span_their_ends() {
        assert_eq!(diverging(-1.0), RGBColor(33, 102, 172));
        assert_eq!(diverging(0.0), RGBColor(247, 247, 247));
        assert_eq!(diverging(1.0), RGBColor(178, 24, 43));
        assert_eq!(diverging(5.0), diverging(1.0));
        assert_eq!(sequential(0.0), RGBColor(68, 1, 84));
        assert_eq!(sequential(1.0), RGBColor(253, 231, 37));
        assert_eq!(sequential(f64::NAN), sequential(0.0));
    }
}
