//! Node animation: glTF animation clips sampled at a time t (STEP, LINEAR with the shortest-arc
//! slerp for rotations, CUBICSPLINE with tangents scaled by the key interval, as the glTF 2.0
//! specification's Appendix C gives them), several clips blended by weight, and the node
//! hierarchy that turns the animated local transforms into every object's world transform.
//!
//! What plays: translation, rotation and scale of nodes, and through them skins (the joints'
//! world transforms, [`Skin::joint_matrices`], read by the GPU skinning pass
//! `crate::passes::skinning`). Morph-weight tracks are read but not applied (the importer names
//! them in a warning). [`Scene::animate`](super::Scene::animate) poses a scene at t.
#![forbid(unsafe_code)]

use glam::{Mat4, Quat, Vec3};

use crate::error::{Error, Result};

/// How a track interpolates between its keys (glTF `sampler.interpolation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// The value of the key at or before t.
    Step,
    /// Linear between the two keys around t (slerp for rotations).
    Linear,
    /// Cubic Hermite between the two keys, with the keys' in- and out-tangents.
    CubicSpline,
}

/// What a track animates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Property {
    /// The node's translation (3 values per key).
    Translation,
    /// The node's rotation, a quaternion x, y, z, w (4 values per key).
    Rotation,
    /// The node's scale (3 values per key).
    Scale,
    /// The node's morph-target weights (one value per target per key; not applied).
    Weights,
}

impl Property {
    /// Values per key.
    pub fn width(self, targets: usize) -> usize {
        match self {
            Property::Translation | Property::Scale => 3,
            Property::Rotation => 4,
            Property::Weights => targets,
        }
    }
}

/// One animated property of one node.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The node (index into [`Animations::nodes`]).
    pub node: usize,
    /// What it animates.
    pub property: Property,
    /// How it interpolates.
    pub interpolation: Interpolation,
    /// Key times in seconds, strictly increasing.
    pub times: Vec<f32>,
    /// Key values, `width` per key (CUBICSPLINE: in-tangent, value, out-tangent per key).
    pub values: Vec<f32>,
    /// Values per key (per element of a CUBICSPLINE triplet).
    pub width: usize,
}

/// A named set of tracks played together (a glTF animation).
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Name (the glTF animation's, or its index).
    pub name: String,
    /// The tracks.
    pub tracks: Vec<Track>,
}

impl Clip {
    /// The clip's length: its last key time (0 for a clip whose keys are all at 0).
    pub fn duration(&self) -> f32 {
        self.tracks
            .iter()
            .filter_map(|t| t.times.last().copied())
            .fold(0.0, f32::max)
    }
}

/// A node's rest transform (the glTF node's TRS or matrix) and its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeRest {
    /// Parent node (None: a root of the scene).
    pub parent: Option<usize>,
    /// The rest transform exactly (a node no playing clip animates keeps it, shear and all).
    pub matrix: Mat4,
    /// Rest translation.
    pub translation: Vec3,
    /// Rest rotation.
    pub rotation: Quat,
    /// Rest scale.
    pub scale: Vec3,
}

/// One clip playing: which, at what time, with what weight, looping or clamped at its ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Playing {
    /// Index into [`Animations::clips`].
    pub clip: usize,
    /// Time in seconds.
    pub time: f32,
    /// Blend weight (the playing clips' weights are normalised per property).
    pub weight: f32,
    /// Wrap t into the clip's length (else clamp to its ends).
    pub looping: bool,
}

/// A skin: its joints (node indices into [`Animations::nodes`]) and their inverse bind
/// matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct Skin {
    /// The joints' nodes.
    pub joints: Vec<usize>,
    /// Per joint, the inverse bind matrix (mesh space to the joint's space at bind time).
    pub inverse_bind: Vec<Mat4>,
}

impl Skin {
    /// The joint matrices for the nodes' world transforms `world`: world(joint) × inverse bind,
    /// mesh space to world space (the skinned mesh's own node transform is ignored, as the
    /// specification says).
    pub fn joint_matrices(&self, world: &[Mat4]) -> Vec<Mat4> {
        self.joints
            .iter()
            .zip(&self.inverse_bind)
            .map(|(&j, ib)| world.get(j).copied().unwrap_or(Mat4::IDENTITY) * *ib)
            .collect()
    }
}

/// A skinned object: its mesh (its own: the skinning pass writes it in place on the GPU), its
/// skin, and per vertex of the mesh up to eight joint influences (indices into the skin's
/// joints, weights summing to 1).
#[derive(Debug, Clone, PartialEq)]
pub struct SkinnedMesh {
    /// Index into the scene's objects.
    pub object: usize,
    /// Index into the scene's meshes.
    pub mesh: usize,
    /// Index into [`Animations::skins`].
    pub skin: usize,
    /// Per vertex: joint indices and weights.
    pub influences: Vec<([u32; 8], [f32; 8])>,
    /// Per joint of the skin: the farthest any vertex it moves lies from it in its bind space
    /// (|inverse bind × position|), −1 for a joint that moves none: the skinned mesh's bounds
    /// at any pose ([`crate::scene::Scene::bounds`]).
    pub joint_reach: Vec<f32>,
}

impl SkinnedMesh {
    /// [`SkinnedMesh::joint_reach`] for `positions` under `skin`.
    pub fn reach(skin: &Skin, influences: &[([u32; 8], [f32; 8])], positions: &[Vec3]) -> Vec<f32> {
        let mut reach = vec![-1.0f32; skin.joints.len()];
        for ((j, w), p) in influences.iter().zip(positions) {
            for k in 0..8 {
                let Some(r) = reach.get_mut(j[k] as usize).filter(|_| w[k] > 0.0) else {
                    continue;
                };
                let d = skin.inverse_bind[j[k] as usize].transform_point3(*p).length();
                *r = r.max(d);
            }
        }
        reach
    }
}

/// A scene's node hierarchy, its clips, and which objects follow which node.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Animations {
    /// Every node, parents before children (a node's parent has a smaller index).
    pub nodes: Vec<NodeRest>,
    /// The clips.
    pub clips: Vec<Clip>,
    /// Per object of the scene that follows a node: (object index, node, the object's transform
    /// in the node's space: identity, or an `EXT_mesh_gpu_instancing` instance's).
    pub objects: Vec<(usize, usize, Mat4)>,
    /// The skins.
    pub skins: Vec<Skin>,
    /// The skinned objects.
    pub skinned: Vec<SkinnedMesh>,
    /// Every node's world transform at the last pose ([`crate::scene::Scene::animate`]); empty:
    /// the rest pose.
    pub pose: Vec<Mat4>,
}

impl Animations {
    /// The clip named `name`, or index `name` if it is a number.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.clips
            .iter()
            .position(|c| c.name == name)
            .or_else(|| name.parse::<usize>().ok().filter(|&i| i < self.clips.len()))
    }

    /// Feeds what the skinned meshes' shapes depend on (their joints' world transforms at the
    /// last pose) to `h`: the caches of what they are drawn into (shadow maps, probe captures)
    /// take it into their signatures, since a skinned object's own transform never changes.
    pub fn hash_skinned_pose<H: std::hash::Hasher>(&self, h: &mut H) {
        use std::hash::Hash;
        if self.skinned.is_empty() {
            return;
        }
        let world = self.posed();
        for s in &self.skinned {
            for &j in self.skins.get(s.skin).map_or(&[][..], |k| &k.joints[..]) {
                if let Some(m) = world.get(j) {
                    m.to_cols_array().iter().for_each(|c| c.to_bits().hash(h));
                }
            }
        }
    }

    /// The nodes' world transforms at the last pose (the rest pose before any).
    pub fn posed(&self) -> Vec<Mat4> {
        if self.pose.len() == self.nodes.len() {
            self.pose.clone()
        } else {
            self.world(&[])
        }
    }

    /// Every node's world transform with `playing` applied (nodes no playing clip animates keep
    /// their rest transform; the clips' values are blended by weight).
    pub fn world(&self, playing: &[Playing]) -> Vec<Mat4> {
        let mut local: Vec<(Vec3, Quat, Vec3)> = self
            .nodes
            .iter()
            .map(|n| (n.translation, n.rotation, n.scale))
            .collect();
        let mut animated = vec![false; self.nodes.len()];
        // Per node and property: the sum of weight × value and of the weights.
        let mut acc: Vec<[(Vec4Sum, f32); 3]> = vec![[(Vec4Sum::default(), 0.0); 3]; self.nodes.len()];
        for p in playing {
            let Some(clip) = self.clips.get(p.clip) else {
                continue;
            };
            // Zero, negative and NaN weights play nothing; nor does a time that is not finite.
            if p.weight.is_nan() || p.weight <= 0.0 || !p.time.is_finite() {
                continue;
            }
            let duration = clip.duration();
            let t = if p.looping && duration > 0.0 {
                p.time.rem_euclid(duration)
            } else {
                p.time
            };
            for track in &clip.tracks {
                let slot = match track.property {
                    Property::Translation => 0,
                    Property::Rotation => 1,
                    Property::Scale => 2,
                    Property::Weights => continue,
                };
                let Some(a) = acc.get_mut(track.node) else {
                    continue;
                };
                let v = sample(track, t);
                let (sum, w) = &mut a[slot];
                sum.add(&v, p.weight, slot == 1);
                *w += p.weight;
            }
        }
        for (node, a) in acc.iter().enumerate() {
            animated[node] = a.iter().any(|p| p.1 > 0.0);
            if a[0].1 > 0.0 {
                local[node].0 = a[0].0.vec3() / a[0].1;
            }
            if a[1].1 > 0.0 {
                local[node].1 = a[1].0.quat();
            }
            if a[2].1 > 0.0 {
                local[node].2 = a[2].0.vec3() / a[2].1;
            }
        }
        let mut world = vec![Mat4::IDENTITY; self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            let (t, r, s) = local[i];
            let m = if animated[i] {
                Mat4::from_scale_rotation_translation(s, r, t)
            } else {
                n.matrix
            };
            world[i] = match n.parent {
                Some(p) if p < i => world[p] * m,
                _ => m,
            };
        }
        world
    }

    /// Checks what sampling relies on: parents before children, tracks on existing nodes, key
    /// times finite, non-negative and strictly increasing, values finite and as many as the
    /// keys need.
    pub fn validate(&self) -> Result<()> {
        for (i, n) in self.nodes.iter().enumerate() {
            if n.parent.is_some_and(|p| p >= i) {
                return Err(Error::Invalid(format!(
                    "animation node {i}: parent after the node"
                )));
            }
        }
        for clip in &self.clips {
            for (k, t) in clip.tracks.iter().enumerate() {
                let what = format!("animation `{}` channel {k}", clip.name);
                if t.node >= self.nodes.len() {
                    return Err(Error::Invalid(format!("{what}: node {} out of range", t.node)));
                }
                if t.times.is_empty() {
                    return Err(Error::Invalid(format!("{what}: no keys")));
                }
                if let Some(x) = t.times.iter().find(|x| !x.is_finite() || **x < 0.0) {
                    return Err(Error::Invalid(format!(
                        "{what}: key time {x} (times must be finite and non-negative)"
                    )));
                }
                if let Some(w) = t.times.windows(2).position(|w| w[1] <= w[0]) {
                    return Err(Error::Invalid(format!(
                        "{what}: key times {} then {} (they must increase strictly)",
                        t.times[w],
                        t.times[w + 1]
                    )));
                }
                let per_key = if t.interpolation == Interpolation::CubicSpline {
                    3 * t.width
                } else {
                    t.width
                };
                if t.values.len() != per_key * t.times.len() {
                    return Err(Error::Invalid(format!(
                        "{what}: {} values for {} keys of {per_key}",
                        t.values.len(),
                        t.times.len()
                    )));
                }
                if t.values.iter().any(|v| !v.is_finite()) {
                    return Err(Error::Invalid(format!("{what}: a key value is not finite")));
                }
            }
        }
        Ok(())
    }
}

/// A weighted sum of 3- or 4-vectors (rotations aligned to the first one's hemisphere, then
/// normalised: the weighted nlerp blend).
#[derive(Debug, Clone, Copy, Default)]
struct Vec4Sum([f32; 4], Option<[f32; 4]>);

impl Vec4Sum {
    fn add(&mut self, v: &[f32], w: f32, rotation: bool) {
        let mut v4 = [0.0; 4];
        v4[..v.len().min(4)].copy_from_slice(&v[..v.len().min(4)]);
        if rotation {
            let first = *self.1.get_or_insert(v4);
            let dot: f32 = first.iter().zip(&v4).map(|(a, b)| a * b).sum();
            if dot < 0.0 {
                v4 = v4.map(|c| -c);
            }
        }
        for (sum, v) in self.0.iter_mut().zip(v4) {
            *sum += w * v;
        }
    }

    fn vec3(&self) -> Vec3 {
        Vec3::new(self.0[0], self.0[1], self.0[2])
    }

    fn quat(&self) -> Quat {
        let q = Quat::from_array(self.0);
        if q.length_squared() > 1e-20 {
            q.normalize()
        } else {
            Quat::IDENTITY
        }
    }
}

/// A track's value at time `t` (clamped to its first and last keys), `width` values; rotations
/// come back unit length.
pub fn sample(track: &Track, t: f32) -> Vec<f32> {
    let w = track.width;
    let times = &track.times;
    let n = times.len();
    let cubic = track.interpolation == Interpolation::CubicSpline;
    // Key k's value (the middle of a CUBICSPLINE triplet), in-tangent and out-tangent.
    let value = |k: usize| -> &[f32] {
        let base = if cubic { (3 * k + 1) * w } else { k * w };
        &track.values[base..base + w]
    };
    let rotation = track.property == Property::Rotation;
    let finish = |mut v: Vec<f32>| {
        if rotation {
            let len = v.iter().map(|c| c * c).sum::<f32>().sqrt();
            if len > 1e-12 {
                v.iter_mut().for_each(|c| *c /= len);
            } else {
                v = vec![0.0, 0.0, 0.0, 1.0];
            }
        }
        v
    };
    // A time that is not finite reads the first key (never an index computed from NaN).
    if n == 1 || !t.is_finite() || t <= times[0] {
        return finish(value(0).to_vec());
    }
    if t >= times[n - 1] {
        return finish(value(n - 1).to_vec());
    }
    // The key interval [k, k + 1] holding t.
    let k = times.partition_point(|&x| x <= t) - 1;
    let (t0, t1) = (times[k], times[k + 1]);
    let td = t1 - t0;
    let s = (t - t0) / td;
    match track.interpolation {
        Interpolation::Step => finish(value(k).to_vec()),
        Interpolation::Linear if rotation => {
            let a = Quat::from_slice(value(k));
            let mut b = Quat::from_slice(value(k + 1));
            // The shortest arc: q and −q are the same rotation.
            if a.dot(b) < 0.0 {
                b = -b;
            }
            finish(a.slerp(b, s).to_array().to_vec())
        }
        Interpolation::Linear => {
            let (a, b) = (value(k), value(k + 1));
            finish(a.iter().zip(b).map(|(a, b)| a + (b - a) * s).collect())
        }
        Interpolation::CubicSpline => {
            // Appendix C: p(s) = (2s³ − 3s² + 1) v_k + td (s³ − 2s² + s) b_k
            //                  + (−2s³ + 3s²) v_{k+1} + td (s³ − s²) a_{k+1}.
            let out_tangent = &track.values[(3 * k + 2) * w..(3 * k + 3) * w];
            let in_tangent = &track.values[(3 * (k + 1)) * w..(3 * (k + 1) + 1) * w];
            let (s2, s3) = (s * s, s * s * s);
            let (h00, h10, h01, h11) = (
                2.0 * s3 - 3.0 * s2 + 1.0,
                s3 - 2.0 * s2 + s,
                -2.0 * s3 + 3.0 * s2,
                s3 - s2,
            );
            let (v0, v1) = (value(k), value(k + 1));
            finish(
                (0..w)
                    .map(|i| h00 * v0[i] + h10 * td * out_tangent[i] + h01 * v1[i] + h11 * td * in_tangent[i])
                    .collect(),
            )
        }
    }
}
