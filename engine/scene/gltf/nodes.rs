//! The node hierarchy: the expansion bound, the depth-first walk that places each mesh
//! instance (morphed copies, skinned meshes, GPU instances), the first camera and the lights,
//! and the skins and animations that refer to the nodes.

use std::collections::{HashMap, HashSet};

use glam::{Mat4, Vec3};

use super::lights::{check_light, light};
use super::{Importer, MAX_INSTANCES, MAX_TRIANGLES};
use crate::error::Result;
use crate::scene::animation::{Animations, NodeRest};
use crate::scene::{Object, Scene};

/// A glTF mesh as made: (engine mesh, material) per primitive.
pub(super) type Prims = Vec<(usize, usize)>;

/// The walk's state across nodes.
struct Walk<'b> {
    buffers: &'b [Vec<u8>],
    /// Each glTF mesh at its default weights.
    prims: &'b [Prims],
    default_material: usize,
    /// Copies morphed by a node's own weights, keyed by mesh and the weights' bits.
    morphed: HashMap<(usize, Vec<u32>), Prims>,
    /// How many nodes draw each glTF mesh.
    mesh_users: Vec<usize>,
    /// Engine meshes a skinned node took as its own.
    skinned_meshes: HashSet<usize>,
    /// Skinned objects: (object, mesh, glTF skin).
    pending_skins: Vec<(usize, usize, usize)>,
    /// The node instances in traversal order (parents first), and the objects placed by them.
    animations: Animations,
}

impl Importer<'_> {
    /// Walks the default scene (else the first, else every root node) depth-first, placing the
    /// meshes, lights and skins into `scene` and reading the animations; returns the first
    /// camera reached with its node's world transform.
    pub(super) fn nodes<'d>(
        &mut self,
        doc: &'d gltf::Document,
        buffers: &[Vec<u8>],
        prims: &[Prims],
        default_material: usize,
        scene: &mut Scene,
    ) -> Result<Option<(gltf::Camera<'d>, Mat4)>> {
        let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(s) => s.nodes().collect(),
            None => {
                let mut child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        child[c.index()] = true;
                    }
                }
                doc.nodes().filter(|n| !child[n.index()]).collect()
            }
        };
        self.check_expansion(doc, &roots, prims, scene)?;
        let mut camera: Option<(gltf::Camera, Mat4)> = None;
        // Each glTF node's instances, for the animations.
        let mut instances: Vec<Vec<usize>> = vec![Vec::new(); doc.nodes().len()];
        let mut mesh_users = vec![0usize; doc.meshes().len()];
        for n in doc.nodes() {
            if let Some(m) = n.mesh() {
                mesh_users[m.index()] += 1;
            }
        }
        let mut walk = Walk {
            buffers,
            prims,
            default_material,
            morphed: HashMap::new(),
            mesh_users,
            skinned_meshes: HashSet::new(),
            pending_skins: Vec::new(),
            animations: Animations::default(),
        };
        // Depth-first in scene order: push in reverse so the first child pops first.
        let mut stack: Vec<(gltf::Node, Mat4, usize, Option<usize>)> = roots
            .into_iter()
            .rev()
            .map(|n| (n, Mat4::IDENTITY, 0, None))
            .collect();
        while let Some((node, parent, depth, parent_instance)) = stack.pop() {
            if depth > 256 {
                return Err(self.err(format!(
                    "node {}: hierarchy deeper than 256 (a cycle?)",
                    node.index()
                )));
            }
            if let gltf::scene::Transform::Decomposed { rotation, .. } = node.transform() {
                // The specification requires a unit quaternion.
                let len = rotation.iter().map(|x| x * x).sum::<f32>().sqrt();
                if !len.is_finite() || (len - 1.0).abs() > 1e-2 {
                    return Err(self.err(format!(
                        "node {}: rotation {rotation:?} is not a unit quaternion (length {len})",
                        node.index()
                    )));
                }
            }
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            let world = parent * local;
            if !world.is_finite() {
                return Err(self.err(format!("node {}: transform is not finite", node.index())));
            }
            let instance = walk.animations.nodes.len();
            let (t, r, s) = node.transform().decomposed();
            walk.animations.nodes.push(NodeRest {
                parent: parent_instance,
                matrix: local,
                translation: Vec3::from(t),
                rotation: glam::Quat::from_array(r),
                scale: Vec3::from(s),
            });
            instances[node.index()].push(instance);
            // A zero scale (a common way to hide a node) has no inverse for its normals: the
            // mesh is not drawn, with a warning.
            let singular = world.determinant().abs() < 1e-18;
            if singular && node.mesh().is_some() {
                self.warn(format!(
                    "node {}: singular transform (a zero scale); its mesh is not drawn",
                    node.index()
                ));
            }
            if let Some(mesh) = node.mesh().filter(|_| !singular) {
                self.place_mesh(&mut walk, doc, &node, &mesh, world, instance, scene)?;
            }
            if let (None, Some(c)) = (&camera, node.camera()) {
                camera = Some((c, world));
            }
            if let Some(l) = node.light() {
                check_light(&l).map_err(|m| self.err(m))?;
                scene.lights.push(light(&l, world));
            }
            let children: Vec<_> = node.children().collect();
            for c in children.into_iter().rev() {
                stack.push((c, world, depth + 1, Some(instance)));
            }
        }
        self.motion(
            doc,
            buffers,
            &instances,
            walk.pending_skins,
            walk.animations,
            scene,
        )?;
        Ok(camera)
    }

    /// Places node `node`'s mesh at `world`: the mesh at its default weights, or a copy morphed
    /// by the node's own weights, or (skinned) the node's own copy; one object per primitive
    /// and per `EXT_mesh_gpu_instancing` instance.
    #[allow(clippy::too_many_arguments)]
    fn place_mesh(
        &mut self,
        walk: &mut Walk<'_>,
        doc: &gltf::Document,
        node: &gltf::Node,
        mesh: &gltf::Mesh,
        world: Mat4,
        instance: usize,
        scene: &mut Scene,
    ) -> Result<()> {
        // A node's own morph weights (other than the mesh's) morph a copy of the mesh.
        let list = match node.weights() {
            Some(w) if Some(w) != mesh.weights() => {
                let weights = self.morph_weights(Some(node), mesh)?;
                let key = (mesh.index(), weights.iter().map(|w| w.to_bits()).collect());
                match walk.morphed.get(&key) {
                    Some(list) => list.clone(),
                    None => {
                        let list =
                            self.mesh_primitives(mesh, walk.buffers, &weights, walk.default_material, scene)?;
                        walk.morphed.insert(key, list.clone());
                        list
                    }
                }
            }
            _ => walk.prims[mesh.index()].clone(),
        };
        // A skinned node's meshes are its own (the skinning pass writes them in place),
        // made only for those whose primitives carry joints.
        let skin = node
            .skin()
            .filter(|_| list.iter().any(|(m, _)| self.influences.contains_key(m)));
        if let (Some(s), None) = (node.skin(), &skin) {
            self.warn(format!(
                "node {}: skin {} but its mesh has no JOINTS_0 and WEIGHTS_0; drawn unskinned",
                node.index(),
                s.index()
            ));
        }
        let list = match &skin {
            // The skinning pass writes a skinned mesh in place: a skinned node takes the
            // mesh itself only when no other node draws it, else its own copy.
            Some(_)
                if walk.mesh_users[mesh.index()] == 1
                    && list.iter().all(|(m, _)| walk.skinned_meshes.insert(*m)) =>
            {
                list
            }
            Some(_) => {
                let weights = self.morph_weights(Some(node), mesh)?;
                self.mesh_primitives(mesh, walk.buffers, &weights, walk.default_material, scene)?
            }
            None => list,
        };
        let instances = self.gpu_instances(doc, node, walk.buffers)?;
        let transforms = match instances {
            Some(t) => t.into_iter().map(|t| world * t).collect(),
            None => vec![world],
        };
        let name = node.name().or(mesh.name()).unwrap_or("node").to_string();
        for (k, transform) in transforms.into_iter().enumerate() {
            if transform.determinant().abs() < 1e-18 {
                continue;
            }
            for &(m, material) in &list {
                let label = if k == 0 {
                    name.clone()
                } else {
                    format!("{name} #{k}")
                };
                if let (Some(s), Some(_)) = (&skin, self.influences.get(&m)) {
                    // The specification: a skinned mesh's node transform is ignored; the
                    // joints place its vertices in the world.
                    scene.objects.push(Object {
                        name: label,
                        mesh: m,
                        material,
                        transform: Mat4::IDENTITY,
                        node: Some(node.index()),
                    });
                    walk.pending_skins.push((scene.objects.len() - 1, m, s.index()));
                    continue;
                }
                scene.objects.push(Object {
                    name: label,
                    mesh: m,
                    material,
                    transform,
                    node: Some(node.index()),
                });
                let offset = world.inverse() * transform;
                walk.animations
                    .objects
                    .push((scene.objects.len() - 1, instance, offset));
            }
        }
        Ok(())
    }

    /// The skins of the skinned objects and the animation clips, validated into
    /// [`Scene::animations`] (left empty when the file has neither).
    fn motion(
        &mut self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
        instances: &[Vec<usize>],
        pending_skins: Vec<(usize, usize, usize)>,
        mut animations: Animations,
        scene: &mut Scene,
    ) -> Result<()> {
        if !pending_skins.is_empty() {
            self.skins(
                doc,
                buffers,
                instances,
                &pending_skins,
                &scene.meshes,
                &mut animations,
            )?;
        }
        if doc.animations().len() > 0 || !pending_skins.is_empty() {
            // Morph targets per node (the width of a weights track).
            let targets: Vec<usize> = doc
                .nodes()
                .map(|n| {
                    n.mesh().map_or(0, |m| {
                        m.primitives().map(|p| p.morph_targets().len()).max().unwrap_or(0)
                    })
                })
                .collect();
            if doc.animations().len() > 0 {
                animations.clips = self.clips(doc, buffers, instances, &targets)?;
            }
            animations.validate().map_err(|e| self.err(e.to_string()))?;
            scene.animations = animations;
        }
        Ok(())
    }

    /// Bounds the node graph's expansion before any object is made: every node's instance and
    /// triangle count (itself plus its children, counted with multiplicity, so a chain of nodes
    /// that each list the next twice is 2^depth) against [`MAX_INSTANCES`] and
    /// [`MAX_TRIANGLES`]; a cycle is an error.
    fn check_expansion(
        &self,
        doc: &gltf::Document,
        roots: &[gltf::Node],
        prims: &[Vec<(usize, usize)>],
        scene: &Scene,
    ) -> Result<()> {
        let n = doc.nodes().len();
        // (instances, triangles) per node, saturating; post-order over an explicit stack.
        let mut count: Vec<Option<(u64, u64)>> = vec![None; n];
        let mut on_path = vec![false; n];
        for root in roots {
            let mut stack = vec![(root.clone(), false)];
            while let Some((node, done)) = stack.pop() {
                let i = node.index();
                if count[i].is_some() {
                    continue;
                }
                if done {
                    on_path[i] = false;
                    let own_tris = node.mesh().map_or(0u64, |m| {
                        prims[m.index()]
                            .iter()
                            .map(|&(mesh, _)| scene.meshes[mesh].triangles() as u64)
                            .sum()
                    });
                    // EXT_mesh_gpu_instancing repeats the node's own mesh, not its children.
                    let copies = super::features::instance_count(doc, &node);
                    let (mut inst, mut tris) = (copies, own_tris.saturating_mul(copies));
                    for c in node.children() {
                        let (ci, ct) = count[c.index()].unwrap_or((0, 0));
                        inst = inst.saturating_add(ci);
                        tris = tris.saturating_add(ct);
                    }
                    count[i] = Some((inst, tris));
                    continue;
                }
                if on_path[i] {
                    return Err(self.err(format!("node {i}: the node graph has a cycle")));
                }
                on_path[i] = true;
                stack.push((node.clone(), true));
                for c in node.children() {
                    if on_path[c.index()] {
                        return Err(self.err(format!("node {}: the node graph has a cycle", c.index())));
                    }
                    if count[c.index()].is_none() {
                        stack.push((c, false));
                    }
                }
            }
        }
        let (inst, tris) = roots.iter().fold((0u64, 0u64), |(a, b), r| {
            let (i, t) = count[r.index()].unwrap_or((0, 0));
            (a.saturating_add(i), b.saturating_add(t))
        });
        if inst > MAX_INSTANCES {
            return Err(self.err(format!(
                "the node graph expands to {inst} node instances, over the limit of {MAX_INSTANCES}"
            )));
        }
        if tris > MAX_TRIANGLES {
            return Err(self.err(format!(
                "the scene expands to {tris} triangles, over the limit of {MAX_TRIANGLES}"
            )));
        }
        Ok(())
    }
}
