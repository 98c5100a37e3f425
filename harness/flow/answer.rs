//! A model's answer array as flows, whichever path it came by (in process, sealed, served): 3D
//! positions, (N_q, T+1, 3) or (M, N_q, T+1, 3), as they are; pixels, (N_q, T+1, 2) or
//! (M, N_q, T+1, 2), lifted sample by sample (`lift.rs`). The shape is checked against the number
//! of values before any is read, so a lying shape is refused rather than misread.

use nalgebra::Point3;

use super::lift::lift_tracks;
use super::{Flow, FlowError, FlowInput, InvalidFlow};

/// The (samples, tracks, steps) of an answer of shape (N_q, T+1, `width`) or
/// (M, N_q, T+1, `width`), checked against its number of values; `None` for any other shape.
fn answer_dims(shape: &[usize], values: usize, width: usize) -> Option<Result<(usize, usize, usize), InvalidFlow>> {
    let (m, n, t1) = match *shape {
        [n, t1, w] if w == width => (1, n, t1),
        [m, n, t1, w] if w == width => (m, n, t1),
        _ => return None,
    };
    // Checked: a shape's product can pass usize, and wrap onto the number of values sent.
    let expected = [m, n, t1, width].iter().try_fold(1usize, |p, &d| p.checked_mul(d));
    Some(if m == 0 {
        Err(InvalidFlow::NoSamples)
    } else if n == 0 || t1 == 0 {
        Err(InvalidFlow::EmptyAxis { shape: shape.to_vec() })
    } else if expected != Some(values) {
        Err(InvalidFlow::ValueCount { shape: shape.to_vec(), values })
    } else {
        Ok((m, n, t1))
    })
}

/// Splits a (N, T+1, 3) or (M, N, T+1, 3) array into flows.
fn flows_from_array(shape: &[usize], data: &[f64]) -> Result<Vec<Flow>, InvalidFlow> {
    let Some(dims) = answer_dims(shape, data.len(), 3) else {
        return Err(InvalidFlow::Shape { shape: shape.to_vec() });
    };
    let (_, n, t1) = dims?;
    Ok(data
        .chunks(n * t1 * 3)
        .map(|sample| Flow {
            tracks: sample.chunks(t1 * 3).map(|tr| tr.chunks(3).map(|p| Point3::new(p[0], p[1], p[2])).collect()).collect(),
        })
        .collect())
}

/// The flows of an answer of `shape`: positions as they are, pixels lifted by `lift.rs`'s rule,
/// which takes the step's camera (`input.camera`).
pub fn answer_flows(shape: &[usize], data: &[f64], input: &FlowInput<'_>) -> Result<Vec<Flow>, FlowError> {
    let Some(dims) = answer_dims(shape, data.len(), 2) else {
        return Ok(flows_from_array(shape, data)?);
    };
    let Some(camera) = input.camera else {
        return Err(InvalidFlow::PixelsWithoutCamera.into());
    };
    let (m, n, t1) = dims?;
    data.chunks(n * t1 * 2)
        .enumerate()
        .map(|(s, sample)| {
            let pixels: Vec<Vec<[f64; 2]>> = sample.chunks(t1 * 2).map(|tr| tr.chunks(2).map(|p| [p[0], p[1]]).collect()).collect();
            lift_tracks(&pixels, input.query, &camera.intrinsics).map_err(|e| InvalidFlow::Lift(e).in_sample(s, m).into())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_split_into_samples_and_tracks() {
        let data: Vec<f64> = (0..2 * 3 * 4 * 3).map(f64::from).collect();
        let f = flows_from_array(&[2, 3, 4, 3], &data).unwrap();
        assert_eq!((f.len(), f[1].len(), f[1].horizon()), (2, 3, 3));
        assert_eq!(f[1].tracks[0][0], Point3::new(36.0, 37.0, 38.0));
        assert_eq!(flows_from_array(&[3, 4, 3], &data[..36]).unwrap().len(), 1);
        assert!(flows_from_array(&[3, 4, 2], &data[..24]).unwrap_err().to_string().contains("expected (N_q"));
        assert!(flows_from_array(&[0, 3, 4, 3], &[]).is_err());
    }

    #[test]
    fn answer_dims_match_the_width_and_count_the_values() {
        assert_eq!(answer_dims(&[5, 4, 2], 40, 2).unwrap().unwrap(), (1, 5, 4));
        assert_eq!(answer_dims(&[2, 5, 4, 3], 120, 3).unwrap().unwrap(), (2, 5, 4));
        assert!(answer_dims(&[5, 4, 3], 60, 2).is_none());
        assert!(answer_dims(&[5, 4], 20, 2).is_none());
        let zero = answer_dims(&[0, 5, 4, 2], 0, 2).unwrap().unwrap_err().to_string();
        assert!(zero.contains("zero samples"), "{zero}");
        let short = answer_dims(&[5, 4, 2], 39, 2).unwrap().unwrap_err().to_string();
        assert!(short.contains("39 values for shape [5, 4, 2]"), "{short}");
    }

    /// Found writing the generated replies (reply_fuzz.rs): an answer with an empty axis, (0, 4, 3)
    /// or (5, 0, 3), split the data into chunks of 0 values and panicked the worker; and a shape
    /// whose product passes usize wrapped onto the number of values sent.
    #[test]
    fn an_empty_axis_or_an_overflowing_shape_is_refused() {
        for shape in [[0, 4, 3], [5, 0, 3]] {
            let e = flows_from_array(&shape, &[]).unwrap_err().to_string();
            assert!(e.contains("no tracks or tracks of no positions"), "{e}");
        }
        let e = flows_from_array(&[0, 0, 4, 3], &[]).unwrap_err().to_string();
        assert!(e.contains("zero samples"), "{e}");
        let huge = 1usize << 63;
        let e = flows_from_array(&[huge, 2, 3], &[]).unwrap_err().to_string();
        assert!(e.contains("0 values for shape"), "{e}");
        let e = flows_from_array(&[3, huge, 2, 3], &[0.0; 6]).unwrap_err().to_string();
        assert!(e.contains("6 values for shape"), "{e}");
    }
}
