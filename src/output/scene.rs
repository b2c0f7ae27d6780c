//! The `/scene` channel: a `foxglove.SceneUpdate` drawing the string coloured by stress.
//!
//! Implements no equation of the paper; it draws the axial stress `sigma(x, t) = E u_x` of
//! Eq. 1 (steady form Eq. 24-25) along the string. The string is vertical in the `world` frame:
//! depth `x` (top = 0) maps to `z = -x * DISPLAY_HEIGHT / l`, so any length from 10 m to 200 m
//! fills the same [`DISPLAY_HEIGHT`] scene units. Below the bottom end sit the hammer
//! (cylinder) and the bit (truncated cone).
//!
//! Colour: diverging map of `s = sigma / sigma_ref`, clamped to [-1, 1]: blue for compression
//! (`s < 0`), white at zero, red for tension. `sigma_ref` is the largest `|sigma|` recorded so
//! far in the run (at least 1 Pa): a deterministic scale that never shrinks, written into the
//! legend text of every message.
//!
//! The message is built once and only its numbers and texts are refilled: no allocation per
//! message once the text buffers have grown.

use std::fmt::Write as _;

use foxglove::schemas::{
    line_primitive, Color, CylinderPrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, TextPrimitive, Timestamp, Vector3,
};

/// Height of the drawn string in scene units (metres of the 3D view), whatever its length.
pub(crate) const DISPLAY_HEIGHT: f64 = 10.0;
/// Line thickness of the string in scene units.
const STRING_THICKNESS: f64 = 0.25;
/// Hammer body: length and diameter in scene units.
const HAMMER_LENGTH: f64 = 1.2;
const HAMMER_DIAMETER: f64 = 0.5;
/// Bit: length and diameter in scene units.
const BIT_LENGTH: f64 = 0.4;
const BIT_DIAMETER: f64 = 0.6;

const IDENTITY: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

fn pose_at(z: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x: 0.0, y: 0.0, z }),
        orientation: Some(IDENTITY),
    })
}

/// Colour of a stress ratio `s` in [-1, 1]: blue - white - red.
pub(crate) fn stress_color(s: f64) -> Color {
    let s = s.clamp(-1.0, 1.0);
    if s >= 0.0 {
        Color {
            r: 1.0,
            g: 1.0 - s,
            b: 1.0 - s,
            a: 1.0,
        }
    } else {
        Color {
            r: 1.0 + s,
            g: 1.0 + s,
            b: 1.0,
            a: 1.0,
        }
    }
}

/// Holds the reusable `SceneUpdate` and the running stress scale.
#[derive(Debug)]
pub(crate) struct SceneDrawer {
    update: SceneUpdate,
    stress_ref_pa: f64,
}

// Index of the primitives inside the single entity.
const TEXT_TIME: usize = 0;
const TEXT_LEGEND: usize = 1;

impl SceneDrawer {
    /// Builds the static parts for nodes at `node_depth_m` on a string of `string_length_m`.
    pub fn new(string_length_m: f64, node_depth_m: &[f64], scenario_name: &str) -> Self {
        let scale = DISPLAY_HEIGHT / string_length_m;
        let points = node_depth_m
            .iter()
            .map(|&x| Point3 {
                x: 0.0,
                y: 0.0,
                z: -x * scale,
            })
            .collect::<Vec<_>>();
        let colors = vec![stress_color(0.0); points.len()];
        let line = LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: pose_at(0.0),
            thickness: STRING_THICKNESS,
            scale_invariant: false,
            points,
            color: Some(stress_color(0.0)),
            colors,
            indices: Vec::new(),
        };
        let bottom = -DISPLAY_HEIGHT;
        let grey = |v: f64| Color {
            r: v,
            g: v,
            b: v,
            a: 1.0,
        };
        let hammer = CylinderPrimitive {
            pose: pose_at(bottom - 0.5 * HAMMER_LENGTH),
            size: Some(Vector3 {
                x: HAMMER_DIAMETER,
                y: HAMMER_DIAMETER,
                z: HAMMER_LENGTH,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(grey(0.45)),
        };
        // Truncated cone widening downwards: the bit face is at the bottom.
        let bit = CylinderPrimitive {
            pose: pose_at(bottom - HAMMER_LENGTH - 0.5 * BIT_LENGTH),
            size: Some(Vector3 {
                x: BIT_DIAMETER,
                y: BIT_DIAMETER,
                z: BIT_LENGTH,
            }),
            bottom_scale: 1.0,
            top_scale: 0.7,
            color: Some(grey(0.25)),
        };
        let text = |z: f64, size: f64, text: String| TextPrimitive {
            pose: Some(Pose {
                position: Some(Vector3 { x: 1.0, y: 0.0, z }),
                orientation: Some(IDENTITY),
            }),
            billboard: true,
            font_size: size,
            scale_invariant: false,
            color: Some(grey(0.9)),
            text,
        };
        let texts = vec![
            text(1.0, 0.4, String::with_capacity(64)),
            text(0.4, 0.3, String::with_capacity(128)),
            text(
                bottom - 0.5 * HAMMER_LENGTH,
                0.3,
                "hammer + bit".to_string(),
            ),
            text(
                0.0,
                0.3,
                format!("top 0 m, bottom {string_length_m} m ({scenario_name})"),
            ),
        ];
        let entity = SceneEntity {
            timestamp: Some(Timestamp::new(0, 0)),
            frame_id: "world".to_string(),
            id: "string".to_string(),
            lifetime: None,
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: vec![hammer, bit],
            lines: vec![line],
            triangles: Vec::new(),
            texts,
            models: Vec::new(),
        };
        Self {
            update: SceneUpdate {
                deletions: Vec::new(),
                entities: vec![entity],
            },
            stress_ref_pa: 1.0,
        }
    }

    /// Refills colours and texts for time `t_ns` and nodal stresses `stress_pa` (finite, one
    /// per node), and returns the message to encode.
    pub fn update(&mut self, t_ns: u64, stress_pa: &[f64]) -> &SceneUpdate {
        let max_abs = stress_pa.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
        self.stress_ref_pa = self.stress_ref_pa.max(max_abs);
        let stress_ref = self.stress_ref_pa;
        let Some(entity) = self.update.entities.first_mut() else {
            return &self.update;
        };
        // t_ns < u32::MAX seconds was checked by the sink.
        entity.timestamp = Some(Timestamp::new(
            (t_ns / 1_000_000_000) as u32,
            (t_ns % 1_000_000_000) as u32,
        ));
        if let Some(line) = entity.lines.first_mut() {
            for (c, s) in line.colors.iter_mut().zip(stress_pa) {
                *c = stress_color(s / stress_ref);
            }
        }
        if let Some(t) = entity.texts.get_mut(TEXT_TIME) {
            t.text.clear();
            let _ = write!(t.text, "t = {:.6} s", t_ns as f64 * 1e-9);
        }
        if let Some(t) = entity.texts.get_mut(TEXT_LEGEND) {
            t.text.clear();
            let _ = write!(
                t.text,
                "stress: blue -{0:.3} MPa (compression), white 0, red +{0:.3} MPa (tension)",
                stress_ref * 1e-6
            );
        }
        &self.update
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_map_ends_and_middle() {
        assert_eq!(stress_color(0.0), stress_color(-0.0));
        let white = stress_color(0.0);
        assert_eq!((white.r, white.g, white.b), (1.0, 1.0, 1.0));
        let red = stress_color(2.0);
        assert_eq!((red.r, red.g, red.b), (1.0, 0.0, 0.0));
        let blue = stress_color(-1.0);
        assert_eq!((blue.r, blue.g, blue.b), (0.0, 0.0, 1.0));
    }

    #[test]
    fn string_spans_display_height() {
        let depths = [0.0, 50.0, 100.0];
        let mut d = SceneDrawer::new(100.0, &depths, "t");
        let u = d.update(1_500_000_000, &[0.0, -2e6, 1e6]);
        let e = &u.entities[0];
        let line = &e.lines[0];
        assert_eq!(line.points[0].z, 0.0);
        assert_eq!(line.points[2].z, -DISPLAY_HEIGHT);
        assert_eq!(line.colors.len(), 3);
        // -2 MPa is the reference: full blue; +1 MPa is half red.
        assert_eq!(line.colors[1].b, 1.0);
        assert_eq!(line.colors[1].r, 0.0);
        assert_eq!(line.colors[2].g, 0.5);
        assert_eq!(e.timestamp, Some(Timestamp::new(1, 500_000_000)));
    }
}
