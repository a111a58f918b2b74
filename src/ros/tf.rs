//! A small tf2 buffer: the transforms of `/tf` and `/tf_static`
//! (`tf2_msgs/msg/TFMessage`), time-indexed, and the transform between any two
//! frames of the tree at a time.
//!
//! As tf2: each frame has one parent (the latest message's); a static transform
//! holds at every time; a dynamic one is interpolated between the two samples
//! around the time asked for (linear in translation, slerp in rotation), and a
//! time of zero asks for the latest transform both frames have. Samples older than
//! [`CACHE_TIME`] behind a frame's newest are dropped. Unlike tf2, which refuses
//! any time outside the samples, a time up to [`TOLERANCE`] past the newest (or
//! before the oldest) sample uses that sample: the node does not wait for
//! transforms, and a load or a contact stamped a few ms after the last `/tf` would
//! otherwise be refused.
//!
//! Bad input is refused per transform (non-finite values, a zero quaternion, a frame
//! its own parent, empty names) and the rest of the message is used; a lookup that
//! cannot be answered says why, naming the frames.

use super::msgs::{time_ns, TransformStamped};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::collections::{HashMap, VecDeque};
use std::time::Duration;

/// How far back dynamic transforms are kept (tf2's default cache time).
pub const CACHE_TIME: Duration = Duration::from_secs(10);

/// How far past the newest (or before the oldest) sample a lookup uses that sample.
pub const TOLERANCE: Duration = Duration::from_millis(100);

/// Most samples kept per frame (a 1 kHz `/tf` over [`CACHE_TIME`]).
const MAX_SAMPLES: usize = 10_000;

/// Most frames the buffer holds; transforms of further frames are refused.
pub const MAX_FRAMES: usize = 10_000;

/// Longest chain of parents walked (deeper trees, or loops, are refused).
const MAX_DEPTH: usize = 1_000;

/// A frame: its parent and its pose in the parent (static, or samples by time).
#[derive(Debug, Clone)]
struct Frame {
    parent: String,
    static_pose: Option<Isometry3<f64>>,
    /// (time, ns; pose), in time order.
    samples: VecDeque<(u64, Isometry3<f64>)>,
}

/// Why a lookup failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TfError {
    /// No transform of this frame has arrived (nor is it any frame's parent).
    UnknownFrame(String),
    /// Both frames are known but in different trees.
    NotConnected(String, String),
    /// A frame on the path has no sample near the time asked for.
    NoSampleAt {
        /// The frame.
        frame: String,
        /// The time asked for, ns.
        time_ns: u64,
        /// Its oldest and newest samples, ns.
        range: (u64, u64),
    },
    /// The parents of a frame loop or go deeper than the limit.
    TooDeep(String),
}

impl std::fmt::Display for TfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = |ns: u64| format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000);
        match self {
            TfError::UnknownFrame(fr) => write!(f, "frame `{fr}` is not in /tf or /tf_static"),
            TfError::NotConnected(a, b) => {
                write!(
                    f,
                    "frames `{a}` and `{b}` are not connected by /tf or /tf_static"
                )
            }
            TfError::NoSampleAt {
                frame,
                time_ns,
                range,
            } => write!(
                f,
                "no transform of `{frame}` at {} s (buffered {} to {} s)",
                s(*time_ns),
                s(range.0),
                s(range.1)
            ),
            TfError::TooDeep(fr) => write!(
                f,
                "the parents of frame `{fr}` loop or are more than {MAX_DEPTH} deep"
            ),
        }
    }
}

/// The transforms received, by child frame.
#[derive(Debug, Clone, Default)]
pub struct TfBuffer {
    frames: HashMap<String, Frame>,
}

fn pose(t: &TransformStamped) -> Result<Isometry3<f64>, String> {
    let p = t.transform.translation;
    let q = t.transform.rotation;
    let values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w];
    if values.iter().any(|v| !v.is_finite()) {
        return Err("a value is not finite".into());
    }
    let q = Quaternion::new(q.w, q.x, q.y, q.z);
    let norm = q.norm();
    if !(norm > 1e-9 && norm.is_finite()) {
        return Err(format!("rotation quaternion of norm {norm:e}"));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p.x, p.y, p.z),
        UnitQuaternion::new_normalize(q),
    ))
}

fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let t = a.translation.vector.lerp(&b.translation.vector, s);
    let r = a
        .rotation
        .try_slerp(&b.rotation, s, 1e-12)
        .unwrap_or(if s < 0.5 { a.rotation } else { b.rotation });
    Isometry3::from_parts(Translation3::from(t), r)
}

impl TfBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        TfBuffer::default()
    }

    /// Number of frames with a transform.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no transform has arrived.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Adds the transforms of a `/tf` (`is_static` false) or `/tf_static` message;
    /// returns the refused ones with why (the others are kept).
    pub fn insert(&mut self, transforms: &[TransformStamped], is_static: bool) -> Vec<String> {
        let mut refused = Vec::new();
        for (i, t) in transforms.iter().enumerate() {
            if let Err(e) = self.insert_one(t, is_static) {
                refused.push(format!(
                    "transforms[{i}] (`{}` → `{}`): {e}",
                    t.header.frame_id, t.child_frame_id
                ));
            }
        }
        refused
    }

    fn insert_one(&mut self, t: &TransformStamped, is_static: bool) -> Result<(), String> {
        let parent = t.header.frame_id.trim_start_matches('/');
        let child = t.child_frame_id.trim_start_matches('/');
        if parent.is_empty() || child.is_empty() {
            return Err("empty frame name".into());
        }
        if parent == child {
            return Err("a frame cannot be its own parent".into());
        }
        let p = pose(t)?;
        if !self.frames.contains_key(child) && self.frames.len() >= MAX_FRAMES {
            return Err(format!("more than {MAX_FRAMES} frames"));
        }
        let frame = self
            .frames
            .entry(child.to_string())
            .or_insert_with(|| Frame {
                parent: parent.to_string(),
                static_pose: None,
                samples: VecDeque::new(),
            });
        if frame.parent != parent {
            // A new parent: the frame's history under the old one no longer applies.
            frame.parent = parent.to_string();
            frame.static_pose = None;
            frame.samples.clear();
        }
        if is_static {
            frame.static_pose = Some(p);
            frame.samples.clear();
            return Ok(());
        }
        frame.static_pose = None;
        let ns = time_ns(&t.header.stamp);
        // In time order; a sample older than the newest goes in its place.
        let at = frame.samples.partition_point(|(s, _)| *s <= ns);
        if at > 0 && frame.samples[at - 1].0 == ns {
            frame.samples[at - 1].1 = p;
        } else {
            frame.samples.insert(at, (ns, p));
        }
        let newest = frame.samples.back().map_or(ns, |(s, _)| *s);
        let horizon = newest.saturating_sub(CACHE_TIME.as_nanos() as u64);
        while frame.samples.len() > MAX_SAMPLES
            || frame.samples.front().is_some_and(|(s, _)| *s < horizon)
        {
            frame.samples.pop_front();
        }
        Ok(())
    }

    /// The pose of `frame` in its parent at `time_ns` (0: the newest).
    fn local(&self, name: &str, frame: &Frame, time_ns: u64) -> Result<Isometry3<f64>, TfError> {
        if let Some(p) = frame.static_pose {
            return Ok(p);
        }
        let (first, last) = match (frame.samples.front(), frame.samples.back()) {
            (Some(a), Some(b)) => (a, b),
            _ => return Err(TfError::UnknownFrame(name.into())),
        };
        if time_ns == 0 {
            return Ok(last.1);
        }
        let tol = TOLERANCE.as_nanos() as u64;
        if time_ns >= last.0 {
            if time_ns - last.0 <= tol {
                return Ok(last.1);
            }
        } else if time_ns <= first.0 {
            if first.0 - time_ns <= tol {
                return Ok(first.1);
            }
        } else {
            let at = frame.samples.partition_point(|(s, _)| *s <= time_ns);
            let (t0, p0) = &frame.samples[at - 1];
            let (t1, p1) = &frame.samples[at];
            let s = (time_ns - t0) as f64 / (t1 - t0) as f64;
            return Ok(interpolate(p0, p1, s));
        }
        Err(TfError::NoSampleAt {
            frame: name.into(),
            time_ns,
            range: (first.0, last.0),
        })
    }

    /// The chain from `frame` up to its root: (frame name, pose in its parent).
    fn chain(&self, frame: &str, time_ns: u64) -> Result<Vec<(String, Isometry3<f64>)>, TfError> {
        let mut out = Vec::new();
        let mut cur = frame.to_string();
        while let Some(f) = self.frames.get(&cur) {
            if out.len() >= MAX_DEPTH {
                return Err(TfError::TooDeep(frame.into()));
            }
            let p = self.local(&cur, f, time_ns)?;
            let parent = f.parent.clone();
            out.push((cur, p));
            cur = parent;
        }
        out.push((cur, Isometry3::identity()));
        Ok(out)
    }

    fn is_known(&self, frame: &str) -> bool {
        self.frames.contains_key(frame) || self.frames.values().any(|f| f.parent == frame)
    }

    /// The transform that maps coordinates in `source` to coordinates in `target`
    /// (tf2's `lookupTransform(target, source, time)`) at `time_ns` (0: the newest).
    ///
    /// # Errors
    /// A frame never seen, frames in different trees, no sample near the time.
    pub fn lookup(
        &self,
        target: &str,
        source: &str,
        time_ns: u64,
    ) -> Result<Isometry3<f64>, TfError> {
        let target = target.trim_start_matches('/');
        let source = source.trim_start_matches('/');
        if target == source {
            return Ok(Isometry3::identity());
        }
        for f in [source, target] {
            if !self.is_known(f) {
                return Err(TfError::UnknownFrame(f.into()));
            }
        }
        let up_s = self.chain(source, time_ns)?;
        let up_t = self.chain(target, time_ns)?;
        // The lowest common ancestor: the first frame of the source's chain that is
        // on the target's.
        let Some((i, j)) = up_s
            .iter()
            .enumerate()
            .find_map(|(i, (n, _))| up_t.iter().position(|(m, _)| m == n).map(|j| (i, j)))
        else {
            return Err(TfError::NotConnected(target.into(), source.into()));
        };
        // ancestor ← source, and ancestor ← target.
        let compose = |c: &[(String, Isometry3<f64>)]| {
            c.iter()
                .rev()
                .fold(Isometry3::identity(), |acc, (_, p)| acc * p)
        };
        let a_s = compose(&up_s[..i]);
        let a_t = compose(&up_t[..j]);
        Ok(a_t.inverse() * a_s)
    }
}

/// Rotates a vector by the rotation of `t` (a direction, a force, a torque).
pub fn rotate(t: &Isometry3<f64>, v: [f64; 3]) -> [f64; 3] {
    let r = t.rotation * Vector3::new(v[0], v[1], v[2]);
    [r.x, r.y, r.z]
}

/// Maps a point by `t`.
pub fn map_point(t: &Isometry3<f64>, p: [f64; 3]) -> [f64; 3] {
    let r = t * nalgebra::Point3::new(p[0], p[1], p[2]);
    [r.x, r.y, r.z]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{Header, Quaternion as Q, Time, Transform, Vector3 as V};

    fn tf(parent: &str, child: &str, sec: i32, xyz: [f64; 3], yaw: f64) -> TransformStamped {
        let (s, c) = (yaw / 2.0).sin_cos();
        TransformStamped {
            header: Header {
                stamp: Time { sec, nanosec: 0 },
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: V {
                    x: xyz[0],
                    y: xyz[1],
                    z: xyz[2],
                },
                rotation: Q {
                    x: 0.0,
                    y: 0.0,
                    z: s,
                    w: c,
                },
            },
        }
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn chains_compose_and_invert() {
        let mut b = TfBuffer::new();
        let half = std::f64::consts::FRAC_PI_2;
        // world → hand: 1 m along x, turned 90° about z; world → object: 2 m along y.
        assert!(b
            .insert(&[tf("world", "hand", 0, [1.0, 0.0, 0.0], half)], true)
            .is_empty());
        assert!(b
            .insert(&[tf("world", "object", 0, [0.0, 2.0, 0.0], 0.0)], true)
            .is_empty());
        // The object's origin in the hand frame: world (0,2,0) → hand: R⁻¹(p − t).
        let t = b.lookup("hand", "object", 0).unwrap();
        assert!(
            close(map_point(&t, [0.0; 3]), [2.0, 1.0, 0.0]),
            "{:?}",
            map_point(&t, [0.0; 3])
        );
        // The object's x axis is the hand's −y.
        assert!(close(rotate(&t, [1.0, 0.0, 0.0]), [0.0, -1.0, 0.0]));
        let back = b.lookup("object", "hand", 0).unwrap();
        assert!(close(
            map_point(&(back * t), [0.3, -0.2, 0.1]),
            [0.3, -0.2, 0.1]
        ));
        // A frame to its root and back, and to itself.
        assert!(close(
            map_point(&b.lookup("world", "hand", 0).unwrap(), [0.0; 3]),
            [1.0, 0.0, 0.0]
        ));
        assert_eq!(b.lookup("hand", "hand", 0).unwrap(), Isometry3::identity());
    }

    #[test]
    fn dynamic_transforms_interpolate_and_keep_to_their_time() {
        let mut b = TfBuffer::new();
        b.insert(&[tf("world", "hand", 10, [0.0; 3], 0.0)], false);
        b.insert(&[tf("world", "hand", 12, [2.0, 0.0, 0.0], 1.0)], false);
        let at = |b: &TfBuffer, s: f64| b.lookup("world", "hand", (s * 1e9) as u64);
        let mid = at(&b, 11.0).unwrap();
        assert!(close(map_point(&mid, [0.0; 3]), [1.0, 0.0, 0.0]));
        assert!((mid.rotation.angle() - 0.5).abs() < 1e-12);
        // Latest with time 0; the newest sample up to TOLERANCE past it.
        assert!(close(
            map_point(&b.lookup("world", "hand", 0).unwrap(), [0.0; 3]),
            [2.0, 0.0, 0.0]
        ));
        assert!(at(&b, 12.05).is_ok());
        let e = at(&b, 12.5).unwrap_err();
        assert!(matches!(e, TfError::NoSampleAt { .. }), "{e}");
        assert!(
            e.to_string().contains("`hand`") && e.to_string().contains("12.500000000"),
            "{e}"
        );
        assert!(at(&b, 9.0).is_err());
        // Samples out of order are put in order; old ones fall out of the cache.
        b.insert(&[tf("world", "hand", 11, [5.0, 0.0, 0.0], 0.0)], false);
        assert!(close(
            map_point(&at(&b, 11.0).unwrap(), [0.0; 3]),
            [5.0, 0.0, 0.0]
        ));
        b.insert(&[tf("world", "hand", 30, [0.0; 3], 0.0)], false);
        assert!(at(&b, 11.0).is_err());
    }

    #[test]
    fn unknown_unconnected_and_bad_transforms_are_errors() {
        let mut b = TfBuffer::new();
        b.insert(&[tf("world", "hand", 0, [0.0; 3], 0.0)], true);
        b.insert(&[tf("table", "object", 0, [0.0; 3], 0.0)], true);
        assert_eq!(
            b.lookup("hand", "nowhere", 0),
            Err(TfError::UnknownFrame("nowhere".into()))
        );
        let e = b.lookup("hand", "object", 0).unwrap_err();
        assert!(matches!(e, TfError::NotConnected(..)), "{e}");
        let bad = tf("world", "x", 0, [f64::NAN, 0.0, 0.0], 0.0);
        let mut zero = tf("world", "y", 0, [0.0; 3], 0.0);
        zero.transform.rotation.w = 0.0;
        let own = tf("z", "z", 0, [0.0; 3], 0.0);
        let refused = b.insert(&[bad, zero, own, tf("world", "ok", 0, [0.0; 3], 0.0)], true);
        assert_eq!(refused.len(), 3, "{refused:?}");
        assert!(
            refused[0].contains("not finite") && refused[1].contains("norm"),
            "{refused:?}"
        );
        assert!(b.lookup("world", "ok", 0).is_ok());
        // A loop is refused, not followed forever.
        b.insert(&[tf("ok", "world", 0, [0.0; 3], 0.0)], true);
        let e = b.lookup("hand", "ok", 0).unwrap_err();
        assert!(matches!(e, TfError::TooDeep(_)), "{e}");
    }
}
