//! Drawing into an RGB frame: thick polylines and dots in pixel coordinates, and the overlay of
//! one policy step (query points, predicted flow, planned TCP path) through the viewer camera.

use nalgebra::{Isometry3, Point2, Point3, Vector3};

use super::camera::ViewerCamera;

pub type Rgb = [u8; 3];

/// The flow's colour along the horizon, from the query points (t = 0) to the last step: yellow
/// to red. Every colour here is an exact entry of the GIF palette, so the overlay survives
/// encoding unchanged.
pub const HORIZON: [Rgb; 6] = [[255, 255, 0], [255, 204, 0], [255, 153, 0], [255, 102, 0], [255, 51, 0], [255, 0, 0]];
pub const QUERY: Rgb = [0, 255, 255];
pub const PATH: Rgb = [255, 255, 255];
pub const AXES: [Rgb; 3] = [[255, 0, 0], [0, 255, 0], [0, 0, 255]];
/// The length of a waypoint's axis triad, metres.
pub const TRIAD_M: f64 = 0.03;

/// An RGB frame, row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Canvas {
    pub fn new(width: usize, height: usize, rgb: Vec<u8>) -> Self {
        assert_eq!(rgb.len(), width * height * 3, "a {width}×{height} RGB frame");
        Self { width, height, rgb }
    }

    pub fn pixel(&self, x: usize, y: usize) -> Rgb {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// A filled square of side 2r + 1 around pixel (x, y); what falls outside is dropped.
    fn stamp(&mut self, x: i64, y: i64, r: i64, c: Rgb) {
        for py in (y - r).max(0)..=(y + r).min(self.height as i64 - 1) {
            for px in (x - r).max(0)..=(x + r).min(self.width as i64 - 1) {
                let i = 3 * (py as usize * self.width + px as usize);
                self.rgb[i..i + 3].copy_from_slice(&c);
            }
        }
    }

    pub fn dot(&mut self, p: Point2<f64>, r: i64, c: Rgb) {
        self.stamp(p.x.floor() as i64, p.y.floor() as i64, r, c);
    }

    /// A segment of half-width `r` pixels. It is first clipped to the image (grown by `r`), so a
    /// far-off end costs nothing and cannot overflow.
    pub fn line(&mut self, a: Point2<f64>, b: Point2<f64>, r: i64, c: Rgb) {
        let m = r as f64 + 1.0;
        let Some((a, b)) = clip(a, b, [-m, self.width as f64 + m], [-m, self.height as f64 + m]) else { return };
        let n = (b.x - a.x).abs().max((b.y - a.y).abs()).ceil().max(1.0) as usize;
        for k in 0..=n {
            let p = a + (b - a) * (k as f64 / n as f64);
            self.dot(p, r, c);
        }
    }
}

/// Liang–Barsky: the part of segment ab inside the box, if any.
fn clip(a: Point2<f64>, b: Point2<f64>, xs: [f64; 2], ys: [f64; 2]) -> Option<(Point2<f64>, Point2<f64>)> {
    if !(a.x.is_finite() && a.y.is_finite() && b.x.is_finite() && b.y.is_finite()) {
        return None;
    }
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-d.x, a.x - xs[0]), (d.x, xs[1] - a.x), (-d.y, a.y - ys[0]), (d.y, ys[1] - a.y)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then(|| (a + d * t0, a + d * t1))
}

/// What one policy step shows, in the world frame: each query point's track (the point first,
/// then its T predicted positions) and the planned TCP poses (the pose at the start first).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Overlay {
    pub tracks: Vec<Vec<Point3<f64>>>,
    pub path: Vec<Isometry3<f64>>,
}

/// How many pixels the overlay's half-widths grow by for a frame `height` pixels tall: none up
/// to 240 rows, one more per further 240, so a line keeps its share of the frame.
pub fn grow_px(height: usize) -> i64 {
    (height / 240).saturating_sub(1) as i64
}

/// The colour of a track's segment `k` of `segments`, by its time along the horizon.
pub fn horizon_colour(k: usize, segments: usize) -> Rgb {
    let at = (k as f64 + 0.5) / segments.max(1) as f64;
    HORIZON[((at * HORIZON.len() as f64) as usize).min(HORIZON.len() - 1)]
}

/// Draws the planned path (a white polyline, an x/y/z = red/green/blue triad per waypoint), then
/// the flow over it (segments coloured by time) and the query points (cyan dots).
pub fn draw_overlay(canvas: &mut Canvas, cam: &ViewerCamera, overlay: &Overlay) {
    let grow = grow_px(canvas.height);
    let segment = |canvas: &mut Canvas, a: &Point3<f64>, b: &Point3<f64>, r: i64, c: Rgb| {
        if let Some((pa, pb)) = cam.project_segment(a, b) {
            canvas.line(pa, pb, r, c);
        }
    };
    for w in overlay.path.windows(2) {
        segment(canvas, &w[0].translation.vector.into(), &w[1].translation.vector.into(), 1 + grow, PATH);
    }
    for x in &overlay.path {
        let o: Point3<f64> = x.translation.vector.into();
        for (axis, c) in [Vector3::x(), Vector3::y(), Vector3::z()].iter().zip(AXES) {
            segment(canvas, &o, &(o + x.rotation * axis * TRIAD_M), grow, c);
        }
    }
    for track in &overlay.tracks {
        let segments = track.len().saturating_sub(1);
        for (k, w) in track.windows(2).enumerate() {
            segment(canvas, &w[0], &w[1], grow, horizon_colour(k, segments));
        }
    }
    for track in &overlay.tracks {
        if let Some(p) = track.first().and_then(|q| cam.project(q)) {
            canvas.dot(p, 1 + grow, QUERY);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blank(w: usize, h: usize) -> Canvas {
        Canvas::new(w, h, vec![0; w * h * 3])
    }

    fn lit(c: &Canvas, colour: Rgb) -> usize {
        c.rgb.chunks_exact(3).filter(|p| *p == colour).count()
    }

    #[test]
    fn the_overlay_grows_with_the_frame() {
        assert_eq!((grow_px(120), grow_px(240), grow_px(360), grow_px(480)), (0, 0, 0, 1));
        // At flowbench.yaml's 480 rows a horizontal flow segment is 2 px taller than at 240.
        let view = |width, height| crate::sim::LookAtCamera {
            position: Point3::new(1.0, 0.0, 0.5),
            look_at: Point3::new(0.0, 0.0, 0.5),
            fovy_deg: 60.0,
            width,
            height,
        };
        let flat = vec![Point3::new(0.0, 0.1, 0.5), Point3::new(0.0, -0.1, 0.5)];
        let rows_lit = |width, height| {
            let mut c = blank(width, height);
            draw_overlay(&mut c, &ViewerCamera::new(&view(width, height)), &Overlay { tracks: vec![flat.clone()], path: Vec::new() });
            (0..height).filter(|&y| c.pixel(width / 2, y) == HORIZON[3]).count()
        };
        // (The segment runs along a pixel boundary, so each is a row taller than its width.)
        assert_eq!(rows_lit(640, 480), rows_lit(320, 240) + 2, "a pixel more on each side");
    }

    #[test]
    fn a_horizontal_line_covers_its_pixels_and_nothing_else() {
        let mut c = blank(20, 10);
        c.line(Point2::new(2.5, 4.5), Point2::new(12.5, 4.5), 0, PATH);
        assert_eq!(lit(&c, PATH), 11);
        for x in 2..=12 {
            assert_eq!(c.pixel(x, 4), PATH);
        }
        assert_eq!(c.pixel(1, 4), [0, 0, 0]);
        assert_eq!(c.pixel(13, 4), [0, 0, 0]);
    }

    #[test]
    fn a_diagonal_line_is_connected_and_thick_lines_are_wider() {
        let mut c = blank(20, 20);
        c.line(Point2::new(0.5, 0.5), Point2::new(19.5, 19.5), 0, PATH);
        for i in 0..20 {
            assert_eq!(c.pixel(i, i), PATH, "gap at {i}");
        }
        let mut thick = blank(20, 20);
        thick.line(Point2::new(0.5, 10.5), Point2::new(19.5, 10.5), 1, PATH);
        assert_eq!(lit(&thick, PATH), 60);
    }

    #[test]
    fn lines_far_outside_are_clipped_cheaply() {
        let mut c = blank(16, 12);
        // Ends a billion pixels away: clipped to the image first, the part inside is drawn.
        c.line(Point2::new(-1e9, 6.5), Point2::new(1e9, 6.5), 0, PATH);
        assert_eq!(lit(&c, PATH), 16);
        c.line(Point2::new(-50.0, -50.0), Point2::new(-10.0, -40.0), 0, QUERY);
        c.line(Point2::new(f64::NAN, 1.0), Point2::new(3.0, 1.0), 0, QUERY);
        assert_eq!(lit(&c, QUERY), 0);
    }

    #[test]
    fn the_horizon_runs_from_yellow_to_red() {
        assert_eq!(horizon_colour(0, 3), HORIZON[1]);
        assert_eq!(horizon_colour(2, 3), HORIZON[5]);
        assert_eq!(horizon_colour(0, 1), HORIZON[3]);
    }

    #[test]
    fn the_overlay_draws_flow_path_and_triads_through_the_camera() {
        let view = crate::sim::LookAtCamera {
            position: Point3::new(1.0, 0.0, 0.5),
            look_at: Point3::new(0.0, 0.0, 0.5),
            fovy_deg: 60.0,
            width: 80,
            height: 60,
        };
        let cam = ViewerCamera::new(&view);
        let track = vec![Point3::new(0.0, 0.1, 0.5), Point3::new(0.0, 0.0, 0.5), Point3::new(0.0, -0.1, 0.5), Point3::new(0.0, -0.2, 0.5)];
        // Turned, so that no axis points at the camera.
        let turn = Vector3::new(0.4, 0.6, 0.3);
        let path = vec![Isometry3::new(Vector3::new(0.0, 0.0, 0.6), turn), Isometry3::new(Vector3::new(0.0, 0.0, 0.7), turn)];
        let mut c = blank(80, 60);
        draw_overlay(&mut c, &cam, &Overlay { tracks: vec![track], path });
        for colour in [QUERY, PATH, HORIZON[1], HORIZON[3], HORIZON[5], AXES[0], AXES[1], AXES[2]] {
            assert!(lit(&c, colour) > 0, "{colour:?} missing");
        }
        // Behind the camera nothing is drawn.
        let mut c = blank(80, 60);
        let behind = vec![Point3::new(2.0, 0.0, 0.5), Point3::new(2.0, 0.1, 0.5)];
        draw_overlay(&mut c, &cam, &Overlay { tracks: vec![behind], path: Vec::new() });
        assert!(c.rgb.iter().all(|&v| v == 0));
    }
}
