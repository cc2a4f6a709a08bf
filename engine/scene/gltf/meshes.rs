//! Meshes: each primitive's accessors checked and read (sparse included), morph targets applied,
//! strips and fans listed, degenerate triangles dropped, normals and tangents made where missing.

use glam::Vec3;

use super::nodes::Prims;
use super::{features, Importer};
use crate::error::Result;
use crate::scene::tangent;
use crate::scene::{Mesh, Scene, Vertex};

impl Importer<'_> {
    /// Every glTF mesh at its default weights, as engine meshes added to `scene`.
    pub(super) fn meshes(
        &mut self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
        default_material: usize,
        scene: &mut Scene,
    ) -> Result<Vec<Prims>> {
        let mut prims: Vec<Vec<(usize, usize)>> = Vec::new();
        for mesh in doc.meshes() {
            let weights = self.morph_weights(None, &mesh)?;
            let list = self.mesh_primitives(&mesh, buffers, &weights, default_material, scene)?;
            prims.push(list);
        }
        Ok(prims)
    }

    /// Checks that an accessor can be read without leaving its buffer views: its own elements
    /// and, for a sparse accessor, its indices (which must increase strictly and stay below its
    /// count, or the reader would drop values) and values.
    pub(super) fn check_accessor(&self, what: &str, a: &gltf::Accessor, buffers: &[Vec<u8>]) -> Result<()> {
        let size = a.size();
        let fits = |view: &gltf::buffer::View,
                    offset: usize,
                    count: usize,
                    elem: usize,
                    label: &str|
         -> Result<()> {
            if count == 0 {
                return Ok(());
            }
            let stride = view.stride().unwrap_or(elem);
            let end = (count - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(offset))
                .and_then(|x| x.checked_add(elem));
            if end.is_none_or(|e| e > view.length()) {
                return Err(self.err(format!(
                    "{what}: accessor {}{label} ({count} elements of {elem} bytes, stride {stride}, offset {offset}) overruns buffer view {} ({} bytes)",
                    a.index(),
                    view.index(),
                    view.length()
                )));
            }
            Ok(())
        };
        match (a.view(), a.sparse()) {
            (Some(view), _) => fits(&view, a.offset(), a.count(), size, "")?,
            (None, None) => {
                return Err(self.err(format!("{what}: accessor {} has no buffer view", a.index())));
            }
            // Sparse without a view: zeros, then the sparse values.
            (None, Some(_)) => {}
        }
        let Some(sparse) = a.sparse() else {
            return Ok(());
        };
        let n = sparse.count();
        if n == 0 || n > a.count() {
            return Err(self.err(format!(
                "{what}: accessor {} has {n} sparse values for {} elements (1 to its count)",
                a.index(),
                a.count()
            )));
        }
        let (indices, values) = (sparse.indices(), sparse.values());
        let isz = indices.index_type().size();
        fits(&indices.view(), indices.offset(), n, isz, " sparse indices")?;
        fits(&values.view(), values.offset(), n, size, " sparse values")?;
        let view = indices.view();
        let data = buffers
            .get(view.buffer().index())
            .map(|b| &b[view.offset() + indices.offset()..])
            .unwrap_or(&[]);
        let stride = view.stride().unwrap_or(isz);
        let mut previous: Option<u64> = None;
        for k in 0..n {
            let b = data.get(k * stride..k * stride + isz).unwrap_or(&[0; 4][..isz]);
            let index = match isz {
                1 => u64::from(b[0]),
                2 => u64::from(u16::from_le_bytes([b[0], b[1]])),
                _ => u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            };
            if index >= a.count() as u64 || previous.is_some_and(|p| index <= p) {
                return Err(self.err(format!(
                    "{what}: accessor {} sparse index {k} is {index}: sparse indices must increase strictly and stay below the count ({})",
                    a.index(),
                    a.count()
                )));
            }
            previous = Some(index);
        }
        Ok(())
    }

    /// A glTF mesh's primitives as engine meshes added to `scene`, morphed by `weights`, each with
    /// its material.
    pub(super) fn mesh_primitives(
        &mut self,
        mesh: &gltf::Mesh,
        buffers: &[Vec<u8>],
        weights: &[f32],
        default_material: usize,
        scene: &mut Scene,
    ) -> Result<Vec<(usize, usize)>> {
        let mut list = Vec::new();
        for p in mesh.primitives() {
            let material = p.material().index().unwrap_or(default_material);
            // A clearcoat normal map needs the tangent frame too (the specification).
            let m = &scene.materials[material];
            let normal_mapped = m.normal_texture.is_some() || m.clearcoat.normal_texture.is_some();
            if let Some((m, influences)) = self.primitive(mesh, &p, buffers, weights, normal_mapped)? {
                scene.meshes.push(m);
                let index = scene.meshes.len() - 1;
                if let Some(i) = influences {
                    self.influences.insert(index, i);
                }
                list.push((index, material));
            }
        }
        Ok(list)
    }

    fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        p: &gltf::Primitive,
        buffers: &[Vec<u8>],
        weights: &[f32],
        normal_mapped: bool,
    ) -> Result<Option<(Mesh, Option<Vec<features::Influence>>)>> {
        let what = format!("mesh {} primitive {}", mesh.index(), p.index());
        use gltf::mesh::Mode;
        let mode = p.mode();
        if matches!(
            mode,
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
        ) {
            self.warn(format!(
                "{what}: {mode:?} primitives are not drawn (triangles only); skipped"
            ));
            return Ok(None);
        }
        self.check_primitive(&what, p, buffers)?;
        let reader = p.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
        let mut positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| self.err(format!("{what}: no POSITION attribute")))?
            .collect();
        let n = positions.len();
        if let Some(i) = positions.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(self.err(format!("{what}: position {i} is not finite")));
        }
        let count_check = |name: &str, len: usize| -> Result<()> {
            if len != n {
                return Err(self.err(format!("{what}: {name} has {len} elements, POSITION has {n}")));
            }
            Ok(())
        };
        let mut normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|i| i.collect());
        if let Some(v) = &normals {
            count_check("NORMAL", v.len())?;
        }
        let uv0: Option<Vec<[f32; 2]>> = reader.read_tex_coords(0).map(|i| i.into_f32().collect());
        if let Some(v) = &uv0 {
            count_check("TEXCOORD_0", v.len())?;
        }
        let uv1: Option<Vec<[f32; 2]>> = reader.read_tex_coords(1).map(|i| i.into_f32().collect());
        if let Some(v) = &uv1 {
            count_check("TEXCOORD_1", v.len())?;
        }
        let mut tangents: Option<Vec<[f32; 4]>> = reader.read_tangents().map(|i| i.collect());
        if let Some(v) = &tangents {
            count_check("TANGENT", v.len())?;
        }
        if weights.iter().any(|&w| w != 0.0) {
            self.apply_morph_targets(
                &what,
                p,
                buffers,
                weights,
                (&mut positions, normals.as_deref_mut(), tangents.as_deref_mut()),
            )?;
            if let Some(i) = positions.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
                return Err(self.err(format!("{what}: morphed position {i} is not finite")));
            }
        }
        let colors: Option<Vec<[f32; 4]>> = reader.read_colors(0).map(|i| i.into_rgba_f32().collect());
        if let Some(v) = &colors {
            count_check("COLOR_0", v.len())?;
        }
        let mut influences = self.influences(&what, p, buffers, n)?;
        let raw: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if let Some(&bad) = raw.iter().find(|&&i| i as usize >= n) {
            return Err(self.err(format!("{what}: index {bad} out of range (vertex count {n})")));
        }
        let mut indices = self.triangle_list(&what, mode, raw);
        let finite2 = |v: [f32; 2]| {
            if v.iter().all(|x| x.is_finite()) {
                v
            } else {
                [0.0; 2]
            }
        };
        let mut vertices: Vec<Vertex> = (0..n)
            .map(|i| Vertex {
                position: positions[i],
                normal: normals.as_ref().map(|v| v[i]).unwrap_or([0.0, 1.0, 0.0]),
                uv0: uv0.as_ref().map(|v| finite2(v[i])).unwrap_or([0.0; 2]),
                uv1: uv1.as_ref().map(|v| finite2(v[i])).unwrap_or([0.0; 2]),
                tangent: tangents.as_ref().map(|v| v[i]).unwrap_or([1.0, 0.0, 0.0, 1.0]),
                color: colors.as_ref().map(|v| v[i]).unwrap_or([1.0; 4]),
            })
            .collect();
        // Drop zero-area triangles.
        let before = indices.len() / 3;
        let pos = |i: u32| Vec3::from(vertices[i as usize].position);
        let kept: Vec<u32> = indices
            .chunks_exact(3)
            .filter(|t| {
                (pos(t[1]) - pos(t[0]))
                    .cross(pos(t[2]) - pos(t[0]))
                    .length_squared()
                    > 0.0
            })
            .flatten()
            .copied()
            .collect();
        let dropped = before - kept.len() / 3;
        if dropped > 0 {
            self.warn(format!("{what}: {dropped} zero-area triangle(s) dropped"));
        }
        indices = kept;
        if indices.is_empty() {
            self.warn(format!("{what}: no drawable triangles; skipped"));
            return Ok(None);
        }
        if p.material().double_sided() {
            let pairs = back_to_back_pairs(&vertices, &indices);
            if pairs > 0 {
                self.warn(format!(
                    "{what}: {pairs} back-to-back triangle pair(s) under a double-sided material: \
                     both faces of each pair are drawn at one depth and z-fight where their \
                     normals differ (the material already lights the back face with the \
                     reversed normal: make it single-sided, or keep one triangle of each pair)"
                ));
            }
        }
        if normals.is_none() {
            // Flat normals: every triangle gets its own three vertices.
            let mut flat = Vec::with_capacity(indices.len());
            for t in indices.chunks_exact(3) {
                let v = [t[0], t[1], t[2]].map(|i| vertices[i as usize]);
                let p = v.map(|v| Vec3::from(v.position));
                let nrm = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Y);
                for mut x in v {
                    x.normal = nrm.to_array();
                    flat.push(x);
                }
            }
            // Each new vertex follows the old one it copies.
            if let Some(inf) = &mut influences {
                *inf = indices.iter().map(|&i| inf[i as usize]).collect();
            }
            indices = (0..flat.len() as u32).collect();
            vertices = flat;
        }
        let mut m = Mesh {
            name: mesh.name().map(str::to_string).unwrap_or_else(|| what.clone()),
            vertices,
            indices,
        };
        self.tangent_frames(&mut m, tangents.is_some(), normal_mapped, influences.as_mut());
        Ok(Some((m, influences)))
    }

    /// Checks what a primitive's reader would otherwise assume: every accessor inside its
    /// buffer views ([`Self::check_accessor`]), unsigned scalar indices, and the accessor types
    /// glTF 2.0 allows for each attribute the importer reads.
    fn check_primitive(&self, what: &str, p: &gltf::Primitive, buffers: &[Vec<u8>]) -> Result<()> {
        for (_, a) in p.attributes() {
            self.check_accessor(what, &a, buffers)?;
        }
        if let Some(a) = p.indices() {
            use gltf::accessor::{DataType, Dimensions};
            let unsigned = matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32);
            if !unsigned || a.dimensions() != Dimensions::Scalar || a.normalized() {
                return Err(self.err(format!(
                    "{what}: indices accessor {} is {:?} {:?}; the specification requires unsigned byte, short or int scalars",
                    a.index(),
                    a.data_type(),
                    a.dimensions()
                )));
            }
            self.check_accessor(what, &a, buffers)?;
        }
        {
            // The accessor types glTF 2.0 allows for each attribute the importer reads (the
            // reader assumes them: any other combination is unreachable inside it).
            use gltf::accessor::{DataType, Dimensions};
            use gltf::Semantic;
            let float =
                |a: &gltf::Accessor, d: Dimensions| a.data_type() == DataType::F32 && a.dimensions() == d;
            let unorm = |a: &gltf::Accessor, d: Dimensions| {
                matches!(a.data_type(), DataType::U8 | DataType::U16) && a.normalized() && a.dimensions() == d
            };
            let rules: [(Semantic, &str, &str); 6] = [
                (Semantic::Positions, "POSITION", "float VEC3"),
                (Semantic::Normals, "NORMAL", "float VEC3"),
                (Semantic::Tangents, "TANGENT", "float VEC4"),
                (
                    Semantic::TexCoords(0),
                    "TEXCOORD_0",
                    "float, normalized unsigned byte or normalized unsigned short VEC2",
                ),
                (
                    Semantic::TexCoords(1),
                    "TEXCOORD_1",
                    "float, normalized unsigned byte or normalized unsigned short VEC2",
                ),
                (
                    Semantic::Colors(0),
                    "COLOR_0",
                    "float, normalized unsigned byte or normalized unsigned short VEC3 or VEC4",
                ),
            ];
            for (semantic, name, allowed) in rules {
                let Some(a) = p.get(&semantic) else {
                    continue;
                };
                let ok = match semantic {
                    Semantic::Positions | Semantic::Normals => float(&a, Dimensions::Vec3),
                    Semantic::Tangents => float(&a, Dimensions::Vec4),
                    Semantic::TexCoords(_) => float(&a, Dimensions::Vec2) || unorm(&a, Dimensions::Vec2),
                    _ => [Dimensions::Vec3, Dimensions::Vec4]
                        .into_iter()
                        .any(|d| float(&a, d) || unorm(&a, d)),
                };
                if !ok {
                    return Err(self.err(format!(
                        "{what}: {name} accessor {} is {:?} {:?}{}; the specification requires {allowed} (KHR_mesh_quantization is not supported)",
                        a.index(),
                        a.data_type(),
                        a.dimensions(),
                        if a.normalized() { " normalized" } else { "" }
                    )));
                }
            }
        }
        Ok(())
    }

    /// A primitive's indices as a triangle list: strips and fans converted, a tail short of a
    /// triangle dropped with a warning.
    fn triangle_list(&mut self, what: &str, mode: gltf::mesh::Mode, raw: Vec<u32>) -> Vec<u32> {
        use gltf::mesh::Mode;
        let mut indices = match mode {
            Mode::TriangleStrip => {
                let mut out = Vec::new();
                for i in 2..raw.len() {
                    if i % 2 == 0 {
                        out.extend([raw[i - 2], raw[i - 1], raw[i]]);
                    } else {
                        out.extend([raw[i - 1], raw[i - 2], raw[i]]);
                    }
                }
                out
            }
            Mode::TriangleFan => {
                let mut out = Vec::new();
                for i in 2..raw.len() {
                    out.extend([raw[i - 1], raw[i], raw[0]]);
                }
                out
            }
            _ => raw,
        };
        if indices.len() % 3 != 0 {
            self.warn(format!(
                "{what}: {} indices is not a multiple of 3; the rest is ignored",
                indices.len()
            ));
            indices.truncate(indices.len() / 3 * 3);
        }
        indices
    }

    /// The mesh's tangent frames and normals made sound: tangents generated where a normal map
    /// needs them and the file has none (skinned vertices keep their influences through the
    /// reordering), given tangents normalised (a degenerate one replaced by an orthonormal
    /// tangent), normals normalised (a degenerate one is +Y) and non-finite colours white.
    fn tangent_frames(
        &self,
        m: &mut Mesh,
        has_tangents: bool,
        normal_mapped: bool,
        influences: Option<&mut Vec<features::Influence>>,
    ) {
        if !has_tangents && normal_mapped {
            match influences {
                None => {
                    tangent::generate(m, self.options.tangents);
                }
                Some(inf) => {
                    // Generation may split and reorder vertices: each carries its source index in
                    // its colour through it (colours are copied as they are), then gets its
                    // colour and influences back.
                    let colors: Vec<[f32; 4]> = m.vertices.iter().map(|v| v.color).collect();
                    for (i, v) in m.vertices.iter_mut().enumerate() {
                        v.color = [i as f32, 0.0, 0.0, 0.0];
                    }
                    tangent::generate(m, self.options.tangents);
                    let mut moved = Vec::with_capacity(m.vertices.len());
                    for v in &mut m.vertices {
                        let src = (v.color[0] as usize).min(colors.len() - 1);
                        v.color = colors[src];
                        moved.push(inf[src]);
                    }
                    *inf = moved;
                }
            }
        } else if has_tangents {
            for v in &mut m.vertices {
                let t = Vec3::from_slice(&v.tangent[..3]);
                let n = Vec3::from(v.normal).normalize_or(Vec3::Y);
                let t = if t.is_finite() && t.length_squared() > 1e-12 {
                    t.normalize()
                } else {
                    tangent::orthonormal_tangent(n)
                };
                v.tangent = [t.x, t.y, t.z, if v.tangent[3] < 0.0 { -1.0 } else { 1.0 }];
            }
        }
        for v in &mut m.vertices {
            let n = Vec3::from(v.normal);
            v.normal = if n.is_finite() && n.length_squared() > 1e-20 {
                n.normalize()
            } else {
                Vec3::Y
            }
            .to_array();
            if !v.color.iter().all(|c| c.is_finite()) {
                v.color = [1.0; 4];
            }
        }
    }
}

/// The triangles of `indices` that lie on the same three positions as an earlier one with the
/// opposite winding (a card modelled as two faces, back to back): drawn double-sided, each
/// pair is two surfaces at one depth. Positions are compared bit for bit.
fn back_to_back_pairs(vertices: &[Vertex], indices: &[u32]) -> usize {
    let mut seen: std::collections::HashMap<[[u32; 3]; 3], [usize; 2]> = std::collections::HashMap::new();
    let mut pairs = 0;
    for t in indices.chunks_exact(3) {
        let mut p = [t[0], t[1], t[2]].map(|i| vertices[i as usize].position.map(f32::to_bits));
        // The winding's parity against the sorted order: the number of swaps a sort makes.
        let mut odd = false;
        for (a, b) in [(0, 1), (1, 2), (0, 1)] {
            if p[a] > p[b] {
                p.swap(a, b);
                odd = !odd;
            }
        }
        let count = seen.entry(p).or_insert([0, 0]);
        // A face pairs with an unpaired face of the other winding.
        if count[usize::from(!odd)] > 0 {
            count[usize::from(!odd)] -= 1;
            pairs += 1;
        } else {
            count[usize::from(odd)] += 1;
        }
    }
    pairs
}
