//! Animation sampling against values computed by hand from the glTF 2.0 specification
//! (Appendix C), the rules at the edges (one key, t outside the clip, quaternions that flip sign
//! between keys, a zero-length clip), bad keys refused, and the Khronos InterpolationTest model's
//! STEP, LINEAR and CUBICSPLINE tracks at key times and between keys. CPU only.
#![forbid(unsafe_code)]

mod common;

use glam::{Mat4, Quat, Vec3};
use texmap::scene::animation::{sample, Animations, Clip, Interpolation, NodeRest, Playing, Property, Track};

fn track(property: Property, interpolation: Interpolation, times: &[f32], values: &[f32]) -> Track {
    Track {
        node: 0,
        property,
        interpolation,
        times: times.to_vec(),
        values: values.to_vec(),
        width: property.width(0),
    }
}

fn close(a: &[f32], b: &[f32], eps: f32) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= eps)
}

#[test]
fn step_linear_and_cubic_spline_by_hand() {
    use Interpolation::*;
    use Property::*;
    let keys = [0.0, 2.0];
    // LINEAR: a quarter of the way from (0, 0, 0) to (4, 2, 0) at t = 0.5.
    let lin = track(Translation, Linear, &keys, &[0.0, 0.0, 0.0, 4.0, 2.0, 0.0]);
    assert!(close(&sample(&lin, 0.5), &[1.0, 0.5, 0.0], 1e-6));
    // STEP: the earlier key until the later key's time.
    let step = track(Translation, Step, &keys, &[0.0, 0.0, 0.0, 4.0, 2.0, 0.0]);
    assert!(close(&sample(&step, 1.99), &[0.0, 0.0, 0.0], 0.0));
    assert!(close(&sample(&step, 2.0), &[4.0, 2.0, 0.0], 0.0));
    // CUBICSPLINE over td = 2 at s = 1/2: the Hermite basis gives (v0 + v1) / 2 + td (b0 − a1) / 8.
    // Key 0: in-tangent ignored, value 0, out-tangent b0 = (2, 0, 0); key 1: in-tangent a1 =
    // (0, 4, 0), value (1, 1, 1), out-tangent ignored.
    let cubic = track(
        Translation,
        CubicSpline,
        &keys,
        &[
            9.0, 9.0, 9.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, //
            0.0, 4.0, 0.0, 1.0, 1.0, 1.0, 9.0, 9.0, 9.0,
        ],
    );
    let want = [0.5 + 2.0 * 2.0 / 8.0, 0.5 - 2.0 * 4.0 / 8.0, 0.5];
    assert!(
        close(&sample(&cubic, 1.0), &want, 1e-6),
        "{:?}",
        sample(&cubic, 1.0)
    );
    // At a key the spline is the key's value, whatever the tangents.
    assert!(close(&sample(&cubic, 0.0), &[0.0; 3], 0.0));
    assert!(close(&sample(&cubic, 2.0), &[1.0; 3], 0.0));
    // Outside the keys: the first or the last value (no extrapolation); one key: constant.
    assert!(close(&sample(&lin, -1.0), &[0.0; 3], 0.0));
    assert!(close(&sample(&lin, 99.0), &[4.0, 2.0, 0.0], 0.0));
    let one = track(Scale, Linear, &[0.5], &[2.0, 2.0, 2.0]);
    for t in [0.0, 0.5, 7.0] {
        assert!(close(&sample(&one, t), &[2.0; 3], 0.0));
    }
}

#[test]
fn rotations_take_the_shortest_arc() {
    // Key 1 is a quarter turn about y written as −q: the same rotation. Halfway is an eighth of
    // a turn, not three eighths the long way round.
    let q1 = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let neg = (-q1).to_array();
    let mut values = Quat::IDENTITY.to_array().to_vec();
    values.extend(neg);
    let t = track(Property::Rotation, Interpolation::Linear, &[0.0, 1.0], &values);
    let mid = Quat::from_slice(&sample(&t, 0.5));
    let want = Quat::from_rotation_y(std::f32::consts::FRAC_PI_4);
    assert!(mid.dot(want).abs() > 1.0 - 1e-6, "{mid:?}");
    // CUBICSPLINE rotations come back unit length.
    let mut cubic = vec![0.0; 4];
    cubic.extend(Quat::IDENTITY.to_array());
    cubic.extend([0.0, 3.0, 0.0, 0.0]);
    cubic.extend([0.0; 4]);
    cubic.extend(q1.to_array());
    cubic.extend([0.0; 4]);
    let c = track(
        Property::Rotation,
        Interpolation::CubicSpline,
        &[0.0, 1.0],
        &cubic,
    );
    let len = sample(&c, 0.3).iter().map(|v| v * v).sum::<f32>().sqrt();
    assert!((len - 1.0).abs() < 1e-6, "length {len}");
}

/// Two nodes, the second a child of the first; a clip moving the parent.
fn two_nodes(clip: Clip) -> Animations {
    let rest = |parent| NodeRest {
        parent,
        matrix: Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)),
        translation: Vec3::new(0.0, 1.0, 0.0),
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };
    Animations {
        nodes: vec![rest(None), rest(Some(0))],
        clips: vec![clip],
        ..Default::default()
    }
}

#[test]
fn hierarchy_blending_looping_and_bad_keys() {
    let slide = Clip {
        name: "slide".into(),
        tracks: vec![track(
            Property::Translation,
            Interpolation::Linear,
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 2.0, 0.0, 0.0],
        )],
    };
    let a = two_nodes(slide.clone());
    a.validate().unwrap();
    let play = |time, weight, looping| Playing {
        clip: 0,
        time,
        weight,
        looping,
    };
    // The child follows its animated parent: (1, 0, 0) + its own rest offset (0, 1, 0).
    let w = a.world(&[play(0.5, 1.0, false)]);
    assert!((w[1].transform_point3(Vec3::ZERO) - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
    // Two clips on one property blend by weight: the same clip at t = 0 (x = 0) with weight 3
    // and at t = 1 (x = 2) with weight 1 gives x = 0.5.
    let w = a.world(&[play(0.0, 3.0, false), play(1.0, 1.0, false)]);
    assert!((w[0].transform_point3(Vec3::ZERO).x - 0.5).abs() < 1e-6);
    // Looping wraps 1.25 to 0.25; clamped stays at the end.
    let x = |t, looping| {
        a.world(&[play(t, 1.0, looping)])[0]
            .transform_point3(Vec3::ZERO)
            .x
    };
    assert!((x(1.25, true) - 0.5).abs() < 1e-6);
    assert!((x(1.25, false) - 2.0).abs() < 1e-6);
    // A zero-length clip (its one key at 0) is its value at every time, looping or not.
    let still = two_nodes(Clip {
        name: "still".into(),
        tracks: vec![track(
            Property::Translation,
            Interpolation::Linear,
            &[0.0],
            &[3.0, 0.0, 0.0],
        )],
    });
    still.validate().unwrap();
    for t in [0.0, 5.0] {
        let x = still.world(&[play(t, 1.0, true)])[0]
            .transform_point3(Vec3::ZERO)
            .x;
        assert_eq!(x, 3.0);
    }
    // A weight of 0 (or NaN) plays nothing: the rest transform.
    for weight in [0.0, f32::NAN] {
        let w = a.world(&[play(0.5, weight, false)]);
        assert_eq!(w[0], Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)));
    }
    // A time that is not finite plays nothing (never an index computed from NaN).
    for time in [f32::INFINITY, f32::NAN] {
        let w = a.world(&[play(time, 1.0, true)]);
        assert_eq!(w[0], Mat4::from_translation(Vec3::new(0.0, 1.0, 0.0)));
        assert!(close(&sample(&slide.tracks[0], time), &[0.0; 3], 0.0));
    }
    // Bad keys are errors naming the problem.
    let bad = |times: &[f32], values: &[f32], needle: &str| {
        let mut c = slide.clone();
        c.tracks[0].times = times.to_vec();
        c.tracks[0].values = values.to_vec();
        let e = two_nodes(c).validate().unwrap_err().to_string();
        assert!(e.contains(needle), "`{e}` does not mention `{needle}`");
    };
    bad(&[0.0, 0.0], &[0.0; 6], "increase strictly");
    bad(&[1.0, 0.5], &[0.0; 6], "increase strictly");
    bad(&[0.0, f32::NAN], &[0.0; 6], "finite and non-negative");
    bad(&[-1.0, 0.5], &[0.0; 6], "finite and non-negative");
    bad(
        &[0.0, 1.0],
        &[0.0, 0.0, 0.0, f32::INFINITY, 0.0, 0.0],
        "not finite",
    );
    bad(&[0.0, 1.0], &[0.0; 5], "5 values for 2 keys");
    bad(&[], &[], "no keys");
}

/// The Khronos InterpolationTest: nine clips, one node each (STEP, LINEAR and CUBICSPLINE on
/// translation, rotation and scale). At every key time the track is that key's value; between
/// keys STEP holds the earlier key, LINEAR translation and scale are the average at the
/// midpoint, a LINEAR rotation is the normalised average of the two keys there (slerp at 1/2),
/// and CUBICSPLINE is (v0 + v1) / 2 + td (b0 − a1) / 8 at the midpoint. The whole scene poses
/// each clip's node to the same values.
#[test]
fn interpolation_test_tracks() {
    let Some(dir) = common::asset_dir("InterpolationTest") else {
        return;
    };
    let mut scene = texmap::scene::gltf::load(
        &dir.join("glTF/InterpolationTest.gltf"),
        texmap::scene::gltf::ImportOptions::default(),
    )
    .unwrap();
    let clips = scene.animations.clips.clone();
    assert_eq!(clips.len(), 9);
    let mut checked = 0;
    for clip in &clips {
        let t = &clip.tracks[0];
        let w = t.width;
        let cubic = t.interpolation == Interpolation::CubicSpline;
        let per = if cubic { 3 * w } else { w };
        let key = |k: usize| &t.values[k * per + if cubic { w } else { 0 }..][..w];
        let unit = |v: Vec<f32>| {
            let l = v.iter().map(|c| c * c).sum::<f32>().sqrt();
            v.into_iter().map(|c| c / l).collect::<Vec<_>>()
        };
        for k in 0..t.times.len() {
            assert!(
                close(&sample(t, t.times[k]), key(k), 1e-5),
                "{}: key {k}",
                clip.name
            );
            if k + 1 == t.times.len() {
                continue;
            }
            let mid = 0.5 * (t.times[k] + t.times[k + 1]);
            let (a, b) = (key(k), key(k + 1));
            let want: Vec<f32> = match t.interpolation {
                Interpolation::Step => a.to_vec(),
                Interpolation::Linear => {
                    let mut b = b.to_vec();
                    if t.property == Property::Rotation
                        && a.iter().zip(&b).map(|(x, y)| x * y).sum::<f32>() < 0.0
                    {
                        b.iter_mut().for_each(|c| *c = -*c);
                    }
                    let avg: Vec<f32> = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
                    if t.property == Property::Rotation {
                        unit(avg)
                    } else {
                        avg
                    }
                }
                Interpolation::CubicSpline => {
                    let td = t.times[k + 1] - t.times[k];
                    let out_tangent = &t.values[k * per + 2 * w..][..w];
                    let in_tangent = &t.values[(k + 1) * per..][..w];
                    let v: Vec<f32> = (0..w)
                        .map(|i| 0.5 * (a[i] + b[i]) + td * (out_tangent[i] - in_tangent[i]) / 8.0)
                        .collect();
                    if t.property == Property::Rotation {
                        unit(v)
                    } else {
                        v
                    }
                }
            };
            assert!(
                close(&sample(t, mid), &want, 1e-5),
                "{}: between keys {k} and {}: {:?}, want {want:?}",
                clip.name,
                k + 1,
                sample(t, mid)
            );
            checked += 1;
        }
    }
    assert!(checked >= 9 * 4, "{checked} intervals checked");
    // Posing the scene: the node of "Linear Translation" moves its object where the track says.
    let i = clips.iter().position(|c| c.name == "Linear Translation").unwrap();
    let t = &clips[i].tracks[0];
    let mid = 0.5 * (t.times[0] + t.times[1]);
    let (object, node, offset) = *scene
        .animations
        .objects
        .iter()
        .find(|(_, n, _)| *n == t.node)
        .expect("the clip's node draws an object");
    let rest = scene.objects[object].transform;
    scene.animate(&[Playing {
        clip: i,
        time: mid,
        weight: 1.0,
        looping: false,
    }]);
    let moved = scene.objects[object].transform;
    assert_ne!(rest, moved, "the object did not move");
    let parent = scene.animations.nodes[node]
        .parent
        .map_or(Mat4::IDENTITY, |p| scene.animations.world(&[])[p]);
    let v = sample(t, mid);
    let want = parent * Mat4::from_translation(Vec3::new(v[0], v[1], v[2])) * offset;
    let at = moved.transform_point3(Vec3::ZERO);
    assert!((at - want.transform_point3(Vec3::ZERO)).length() < 1e-5, "{at}");
}
