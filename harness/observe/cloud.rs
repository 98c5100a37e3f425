//! Back-projection of a rendered depth + segmentation (+ RGB) image into a camera-frame cloud.

use nalgebra::Point3;

use super::{Cloud, Intrinsics, ObserveError};

/// Which pixels [`backproject`] keeps.
#[derive(Debug, Clone, PartialEq)]
pub struct BackprojectOptions {
    /// Nearest accepted depth (z), metres, inclusive.
    pub min_depth: f64,
    /// Farthest accepted depth (z), metres, inclusive.
    pub max_depth: f64,
    /// Pixel subsampling: every `stride`-th row and column, starting at (0, 0). 1 = every pixel.
    pub stride: usize,
}

impl Default for BackprojectOptions {
    fn default() -> Self {
        Self { min_depth: 0.05, max_depth: 3.0, stride: 1 }
    }
}

impl BackprojectOptions {
    /// Checks the stride and the depth range.
    pub fn validate(&self) -> Result<(), ObserveError> {
        if self.stride == 0 {
            return Err(ObserveError::InvalidOption { field: "stride", reason: "must be at least 1".into() });
        }
        if !(self.min_depth.is_finite() && self.max_depth.is_finite()) || self.min_depth > self.max_depth {
            return Err(ObserveError::InvalidOption {
                field: "min_depth/max_depth",
                reason: format!("need finite min_depth <= max_depth, got [{}, {}]", self.min_depth, self.max_depth),
            });
        }
        Ok(())
    }
}

fn check_len(buffer: &'static str, expected: usize, actual: usize) -> Result<(), ObserveError> {
    if expected == actual {
        Ok(())
    } else {
        Err(ObserveError::BufferSize { buffer, expected, actual })
    }
}

/// Back-projects an H×W image (row-major, row 0 at the top) into the camera's OpenCV optical
/// frame (x right, y down, z forward, metres).
///
/// `depth` is linear depth along the optical axis (z) in metres, `seg` the segmentation id of
/// each pixel (-1 = none), `rgb` optional H×W×3 bytes (colours become f32 in [0, 1]; without it
/// every colour is 0.5 grey), `removed` optional H×W flags of pixels to drop (the robot mask).
/// Pixels with non-finite depth, depth outside `[min_depth, max_depth]` or set in `removed` are
/// skipped. Points come out in pixel order.
pub fn backproject(
    depth: &[f32],
    seg: &[i32],
    rgb: Option<&[u8]>,
    removed: Option<&[bool]>,
    k: &Intrinsics,
    opts: &BackprojectOptions,
) -> Result<Cloud, ObserveError> {
    backproject_where(depth, seg, rgb, removed, k, opts, |_| true)
}

/// [`backproject`], keeping only the points `keep` accepts. A scan keeps its workspace, under
/// half of the image's points: testing each point as it is made spares building, and then
/// copying, the rest.
pub fn backproject_where(
    depth: &[f32],
    seg: &[i32],
    rgb: Option<&[u8]>,
    removed: Option<&[bool]>,
    k: &Intrinsics,
    opts: &BackprojectOptions,
    keep: impl Fn(&Point3<f64>) -> bool,
) -> Result<Cloud, ObserveError> {
    opts.validate()?;
    let (w, h) = (k.width, k.height);
    let n = w * h;
    check_len("depth", n, depth.len())?;
    check_len("seg", n, seg.len())?;
    if let Some(rgb) = rgb {
        check_len("rgb", n * 3, rgb.len())?;
    }
    if let Some(removed) = removed {
        check_len("removed", n, removed.len())?;
    }

    let mut cloud = Cloud::default();
    for r in (0..h).step_by(opts.stride) {
        let v = r as f64 + 0.5;
        for c in (0..w).step_by(opts.stride) {
            let i = r * w + c;
            let z = f64::from(depth[i]);
            if !z.is_finite() || z < opts.min_depth || z > opts.max_depth {
                continue;
            }
            if removed.is_some_and(|m| m[i]) {
                continue;
            }
            let u = c as f64 + 0.5;
            let p = Point3::new((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z);
            if !keep(&p) {
                continue;
            }
            cloud.points.push(p);
            cloud.colors.push(match rgb {
                Some(rgb) => [f32::from(rgb[3 * i]) / 255.0, f32::from(rgb[3 * i + 1]) / 255.0, f32::from(rgb[3 * i + 2]) / 255.0],
                None => [0.5; 3],
            });
            cloud.labels.push(seg[i]);
        }
    }
    Ok(cloud)
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 8;
    const H: usize = 6;

    fn k() -> Intrinsics {
        Intrinsics { width: W, height: H, fx: 4.0, fy: 5.0, cx: 4.0, cy: 3.0 }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn plane_at_one_metre_backprojects_to_z_one_with_pinhole_xy() {
        let depth = vec![1.0f32; W * H];
        let seg = vec![3; W * H];
        let cloud = backproject(&depth, &seg, None, None, &k(), &BackprojectOptions::default()).unwrap();
        assert_eq!(cloud.len(), W * H);
        assert!(cloud.points.iter().all(|p| close(p.z, 1.0)));
        // Top-left pixel: centre (0.5, 0.5) → left of and above the principal point.
        let p = cloud.points[0];
        assert!(close(p.x, (0.5 - 4.0) / 4.0) && close(p.y, (0.5 - 3.0) / 5.0));
        // Bottom-right pixel.
        let p = cloud.points[W * H - 1];
        assert!(close(p.x, (7.5 - 4.0) / 4.0) && close(p.y, (5.5 - 3.0) / 5.0));
        // Pixel (row 2, col 3) has its centre half a pixel up-left of the principal point.
        let p = cloud.points[2 * W + 3];
        assert!(close(p.x, -0.5 / 4.0) && close(p.y, -0.5 / 5.0));
        assert!(cloud.colors.iter().all(|c| *c == [0.5; 3]));
        assert!(cloud.labels.iter().all(|&l| l == 3));
    }

    #[test]
    fn depth_scales_x_and_y() {
        let depth = vec![2.0f32; W * H];
        let seg = vec![0; W * H];
        let cloud = backproject(&depth, &seg, None, None, &k(), &BackprojectOptions::default()).unwrap();
        let p = cloud.points[W * H - 1];
        assert!(close(p.x, 2.0 * 3.5 / 4.0) && close(p.y, 2.0 * 2.5 / 5.0) && close(p.z, 2.0));
    }

    /// The points `keep` accepts, each with its colour and label, as back-projecting everything
    /// and then selecting them would give.
    #[test]
    fn kept_points_are_those_of_the_whole_cloud_that_pass() {
        let depth: Vec<f32> = (0..W * H).map(|i| 0.5 + (i % 5) as f32 * 0.25).collect();
        let seg: Vec<i32> = (0..W * H).map(|i| (i % 3) as i32).collect();
        let rgb: Vec<u8> = (0..W * H * 3).map(|i| (i * 7 % 256) as u8).collect();
        let opts = BackprojectOptions::default();
        let keep = |p: &Point3<f64>| p.x > -0.1 && p.z < 1.2;
        let all = backproject(&depth, &seg, Some(&rgb), None, &k(), &opts).unwrap();
        let chosen: Vec<usize> = (0..all.len()).filter(|&i| keep(&all.points[i])).collect();
        assert!(!chosen.is_empty() && chosen.len() < all.len());
        assert_eq!(backproject_where(&depth, &seg, Some(&rgb), None, &k(), &opts, keep).unwrap(), all.select(&chosen));
    }

    #[test]
    fn removed_pixels_are_dropped() {
        let depth = vec![1.0f32; W * H];
        let seg: Vec<i32> = (0..W * H).map(|i| (i % 4) as i32 - 1).collect();
        let removed: Vec<bool> = seg.iter().map(|&l| l == 1 || l == 2).collect();
        let cloud = backproject(&depth, &seg, None, Some(&removed), &k(), &BackprojectOptions::default()).unwrap();
        assert_eq!(cloud.len(), W * H / 2);
        assert!(cloud.labels.iter().all(|&l| l == -1 || l == 0));
        let err = backproject(&depth, &seg, None, Some(&removed[1..]), &k(), &BackprojectOptions::default()).unwrap_err();
        assert!(err.to_string().contains("removed"), "{err}");
    }

    #[test]
    fn out_of_range_and_non_finite_depth_is_removed() {
        let mut depth = vec![1.0f32; W * H];
        depth[0] = 0.01; // too near
        depth[1] = 5.0; // too far
        depth[2] = f32::NAN;
        depth[3] = f32::INFINITY;
        depth[4] = 0.05; // exactly min: kept
        depth[5] = 3.0; // exactly max: kept
        let seg = vec![0; W * H];
        let cloud = backproject(&depth, &seg, None, None, &k(), &BackprojectOptions::default()).unwrap();
        assert_eq!(cloud.len(), W * H - 4);
        assert!(cloud.points.iter().all(|p| p.z >= 0.05 && p.z <= 3.0));
    }

    #[test]
    fn colours_are_scaled_to_unit_range() {
        let depth = vec![1.0f32; W * H];
        let seg = vec![0; W * H];
        let mut rgb = vec![0u8; W * H * 3];
        rgb[0..3].copy_from_slice(&[255, 0, 51]);
        let cloud = backproject(&depth, &seg, Some(&rgb), None, &k(), &BackprojectOptions::default()).unwrap();
        let c = cloud.colors[0];
        assert!((c[0] - 1.0).abs() < 1e-6 && c[1] == 0.0 && (c[2] - 0.2).abs() < 1e-6);
        assert_eq!(cloud.colors[1], [0.0; 3]);
    }

    #[test]
    fn stride_subsamples_rows_and_columns() {
        let depth = vec![1.0f32; W * H];
        let seg = vec![0; W * H];
        let opts = BackprojectOptions { stride: 3, ..Default::default() };
        let cloud = backproject(&depth, &seg, None, None, &k(), &opts).unwrap();
        // Rows 0, 3 and columns 0, 3, 6.
        assert_eq!(cloud.len(), 2 * 3);
        assert!(close(cloud.points[1].x, (3.5 - 4.0) / 4.0));
        assert!(close(cloud.points[3].y, (3.5 - 3.0) / 5.0));
    }

    #[test]
    fn length_mismatch_names_the_buffer_and_both_sizes() {
        let depth = vec![1.0f32; W * H];
        let seg = vec![0; W * H];
        let opts = BackprojectOptions::default();
        let err = backproject(&depth[1..], &seg, None, None, &k(), &opts).unwrap_err();
        assert_eq!(err, ObserveError::BufferSize { buffer: "depth", expected: 48, actual: 47 });
        let err = backproject(&depth, &seg[..10], None, None, &k(), &opts).unwrap_err();
        assert!(err.to_string().contains("seg") && err.to_string().contains("48"));
        let rgb = vec![0u8; W * H];
        let msg = backproject(&depth, &seg, Some(&rgb), None, &k(), &opts).unwrap_err().to_string();
        assert!(msg.contains("rgb") && msg.contains("144") && msg.contains("48"), "{msg}");
    }

    #[test]
    fn invalid_options_are_rejected() {
        let depth = vec![1.0f32; W * H];
        let seg = vec![0; W * H];
        let opts = BackprojectOptions { stride: 0, ..Default::default() };
        let err = backproject(&depth, &seg, None, None, &k(), &opts).unwrap_err();
        assert!(err.to_string().contains("stride"));
        let opts = BackprojectOptions { min_depth: 2.0, max_depth: 1.0, ..Default::default() };
        assert!(backproject(&depth, &seg, None, None, &k(), &opts).is_err());
    }
}
