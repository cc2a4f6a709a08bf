#!/usr/bin/env python3
"""The engine's side of the peer scenes that are the peers' own model files: each reads a
Sascha Willems asset from the peers work folder (never from this repository), adds the peer's
camera and light as glTF nodes, and writes the result into the work folder's peers/ directory,
where the engine's runs load it with --scene.

  f-voyager.gltf   `multisampling`: models/voyager.gltf as loaded there (node transforms baked,
                   Y flipped for a projection that is not flipped), seen by its look-at camera
                   (60 degree vertical field of view, near 0.1, far 256, rotation (0, -90, 0),
                   translation (2.5, 2.5, -7.5)) and lit by its one light, which the vertex shader
                   keeps at a fixed offset from the camera and never attenuates: here a
                   directional light from that position towards the model. The peer culls back
                   faces whatever a material says, so its materials are single-sided here;
                   f-voyager-double.gltf keeps the file's double-sided materials (what the
                   engine draws of the file as it is).

  g-cascades.gltf  `shadowmappingcascade`: models/terrain_gridlines.gltf and models/oaktree.gltf at
                   its five tree positions, as one file; its first-person camera (45 degrees, near
                   0.5, far 48, position (-0.12, 1.14, -2.25), rotation (-17, 7, 0)) and its sun at
                   its starting time (0.2 of a turn, 45 degrees high). The leaves' material is
                   alpha-tested at 0.5 (the file says BLEND; the peer draws them opaque and
                   discards alpha < 0.5 in both passes).

  h-pbribl.gltf    `pbribl`: models/sphere.gltf ten times in his row (x = (i - 5) * 2.15), his
  h-env.hdr        "Black" material with roughness 1 - i/10 and metalness i/10 (both clamped to
                   [0.005, 1]), his first-person camera (60 degrees, near 0.1, far 256, position
                   (0.55, 0.85, 12), rotation (-3.75, 180, 0)) and his four point lights at
                   (+-15, 7.5, +-15). His environment, textures/hdr/pisa_cube.ktx, is not in the
                   asset snapshot (files of 4 MiB and more are missing): both sides get one
                   synthetic sky instead, written here as his cube (vulkan-sw/assets/textures/
                   hdr/pisa_cube.ktx: KTX 1, RGBA16F, 256 x 256 faces, full mip chain) and as the
                   engine's equirectangular h-env.hdr (512 x 256, Radiance RGBE), from the same
                   function of the direction.

How the peer's camera maps to glTF (the peer's frame is Y-down; F = diag(1, -1, 1)): the peer draws
P * V * F * x with an unflipped P on a Y-down viewport, the same image as a Y-up projection of
F * V * F * x. For V = T(t) * Ry(a), F * V * F = T(F t) * Ry(a), so the camera sits at
-Ry(-a) * F t and looks along Ry(-a) * (0, 0, -1).

Usage: python3 scripts/peer_scenes.py WORK   (WORK holds vulkan-sw/assets and peers/)
"""
import copy
import json
import math
import os
import sys


def camera_from_lookat(rotation_y_deg, translation):
    """The world position and glTF rotation quaternion of the peer's look-at camera with a
    rotation about Y only (the scenes here need no other)."""
    a = math.radians(rotation_y_deg)
    tx, ty, tz = translation[0], -translation[1], translation[2]
    # Ry(-a) applied to -(tx, ty, tz).
    c, s = math.cos(-a), math.sin(-a)
    pos = (-(c * tx + s * tz), -ty, -(-s * tx + c * tz))
    # The camera's rotation is Ry(-a): a quaternion about +Y by -a.
    q = (0.0, math.sin(-a / 2), 0.0, math.cos(-a / 2))
    return pos, q


def look_rotation(direction):
    """The quaternion turning glTF's light/camera axis (0, 0, -1) onto `direction`."""
    dx, dy, dz = direction
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    dx, dy, dz = dx / n, dy / n, dz / n
    # Half-way vector between (0, 0, -1) and d: q = (axis * sin, cos) from the cross and dot.
    ax, ay, az = dy, -dx, 0.0  # (0, 0, -1) x d
    w = 1.0 - dz  # 1 + dot((0, 0, -1), d)
    if w < 1e-6:
        return (0.0, 1.0, 0.0, 0.0)
    qn = math.sqrt(ax * ax + ay * ay + az * az + w * w)
    return (ax / qn, ay / qn, az / qn, w / qn)


def with_camera_and_light(doc, name, yfov_deg, aspect, znear, zfar, cam_pos, cam_rot, light_dir, lux):
    d = copy.deepcopy(doc)
    d.setdefault('cameras', []).append({
        'type': 'perspective', 'name': name,
        'perspective': {'yfov': math.radians(yfov_deg), 'aspectRatio': aspect, 'znear': znear, 'zfar': zfar},
    })
    d.setdefault('extensions', {}).setdefault('KHR_lights_punctual', {}).setdefault('lights', []).append(
        {'type': 'directional', 'name': name + ' light', 'color': [1.0, 1.0, 1.0], 'intensity': lux})
    used = d.setdefault('extensionsUsed', [])
    if 'KHR_lights_punctual' not in used:
        used.append('KHR_lights_punctual')
    nodes = d['nodes']
    nodes.append({'name': name + ' camera', 'camera': len(d['cameras']) - 1,
                  'translation': list(cam_pos), 'rotation': list(cam_rot)})
    cam_node = len(nodes) - 1
    nodes.append({'name': name + ' light', 'rotation': list(look_rotation(light_dir)),
                  'extensions': {'KHR_lights_punctual': {'light': len(d['extensions']['KHR_lights_punctual']['lights']) - 1}}})
    light_node = len(nodes) - 1
    scene = d['scenes'][d.get('scene', 0)]
    scene['nodes'] = list(scene['nodes']) + [cam_node, light_node]
    return d


def camera_first_person(rotation_deg, position):
    """The world position and rotation of the peer's first-person camera (view = Rx * Ry * T in
    its flipped frame; see the module's docstring: F * Rx(a) * F = Rx(-a), F * Ry(b) * F = Ry(b),
    so the Y-up view is Rx(-a) * Ry(b) * T(F p), and the camera is at -F p, turned by
    Ry(-b) * Rx(a))."""
    a, b = math.radians(rotation_deg[0]), math.radians(rotation_deg[1])
    pos = (-position[0], position[1], -position[2])
    qy = (0.0, math.sin(-b / 2), 0.0, math.cos(-b / 2))
    qx = (math.sin(a / 2), 0.0, 0.0, math.cos(a / 2))
    return pos, quat_mul(qy, qx)


def quat_mul(p, q):
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return (pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz)


def merge(a, b, b_node_transforms):
    """`a` with `b`'s content appended (every index of b moved past a's), b's scene nodes placed
    once under each of `b_node_transforms` (a dict of node fields)."""
    d = copy.deepcopy(a)
    b = copy.deepcopy(b)
    off = {k: len(d.get(k, [])) for k in
           ('buffers', 'bufferViews', 'accessors', 'images', 'samplers', 'textures', 'materials', 'meshes', 'nodes')}
    for v in b.get('bufferViews', []):
        v['buffer'] += off['buffers']
    for acc in b.get('accessors', []):
        if 'bufferView' in acc:
            acc['bufferView'] += off['bufferViews']
    for im in b.get('images', []):
        if 'bufferView' in im:
            im['bufferView'] += off['bufferViews']
    for t in b.get('textures', []):
        if 'source' in t:
            t['source'] += off['images']
        if 'sampler' in t:
            t['sampler'] += off['samplers']

    def retex(info):
        if isinstance(info, dict) and 'index' in info:
            info['index'] += off['textures']
    for m in b.get('materials', []):
        for k in ('normalTexture', 'occlusionTexture', 'emissiveTexture'):
            retex(m.get(k))
        pbr = m.get('pbrMetallicRoughness', {})
        for k in ('baseColorTexture', 'metallicRoughnessTexture'):
            retex(pbr.get(k))
    for mesh in b.get('meshes', []):
        for prim in mesh['primitives']:
            prim['attributes'] = {k: v + off['accessors'] for k, v in prim['attributes'].items()}
            if 'indices' in prim:
                prim['indices'] += off['accessors']
            if 'material' in prim:
                prim['material'] += off['materials']
    for n in b.get('nodes', []):
        if 'mesh' in n:
            n['mesh'] += off['meshes']
        if 'children' in n:
            n['children'] = [c + off['nodes'] for c in n['children']]
    for k in ('buffers', 'bufferViews', 'accessors', 'images', 'samplers', 'textures', 'materials', 'meshes', 'nodes'):
        d.setdefault(k, []).extend(b.get(k, []))
    roots = [r + off['nodes'] for r in b['scenes'][b.get('scene', 0)]['nodes']]
    if any('children' in d['nodes'][r] for r in roots):
        raise ValueError('merge: the placed scene\'s roots must have no children')
    scene = d['scenes'][d.get('scene', 0)]
    for k, t in enumerate(b_node_transforms):
        # A node has one parent: the first placement takes the roots, each later one copies.
        children = roots if k == 0 else []
        for r in roots if k > 0 else []:
            d['nodes'].append(copy.deepcopy(d['nodes'][r]))
            children.append(len(d['nodes']) - 1)
        d['nodes'].append(dict(t, children=list(children)))
        scene['nodes'].append(len(d['nodes']) - 1)
    return d


def cascades(work, out):
    models = os.path.join(work, 'vulkan-sw', 'assets', 'models')
    terrain, tree = os.path.join(models, 'terrain_gridlines.gltf'), os.path.join(models, 'oaktree.gltf')
    if not (os.path.exists(terrain) and os.path.exists(tree)):
        print(f'peer_scenes: skipped g-cascades.gltf: {terrain} or {tree} is missing', file=sys.stderr)
        return
    with open(terrain) as f:
        t = json.load(f)
    with open(tree) as f:
        o = json.load(f)
    for m in o['materials']:
        if m.get('alphaMode') == 'BLEND':
            m['alphaMode'], m['alphaCutoff'] = 'MASK', 0.5
    # The peer adds these offsets to the (Y-flipped) vertices: negated Y here.
    spots = [(0.0, 0.0, 0.0), (1.25, 0.25, 1.25), (-1.25, -0.2, 1.25), (1.25, 0.1, -1.25), (-1.25, -0.25, -1.25)]
    d = merge(t, o, [{'name': f'tree {i}', 'translation': [x, -y, z]} for i, (x, y, z) in enumerate(spots)])
    pos, rot = camera_first_person((-17.0, 7.0), (-0.12, 1.14, -2.25))
    # The sun at the peer's starting time 0.2: lightPos = (cos a, -1, sin a) * 20 in its flipped
    # frame, i.e. (cos a, 1, sin a) * 20 here; the light travels from there towards the origin.
    ang = math.radians(0.2 * 360.0)
    direction = (-math.cos(ang), -1.0, -math.sin(ang))
    d = with_camera_and_light(d, 'shadowmappingcascade', 45.0, 1280 / 720, 0.5, 48.0, pos, rot, direction, 3.0)
    path = os.path.join(out, 'g-cascades.gltf')
    with open(path, 'w') as f:
        json.dump(d, f)
    print(f'peer_scenes: wrote {path}', file=sys.stderr)


def sky(d):
    """The synthetic environment's linear radiance in direction d (unit): a ground-horizon-zenith
    gradient and a small bright sun."""
    x, y, z = d
    sun = (0.4, 0.6, -0.69)
    n = math.sqrt(sum(c * c for c in sun))
    cs = max(0.0, (x * sun[0] + y * sun[1] + z * sun[2]) / n)
    if y >= 0:
        t = y
        base = tuple(h * (1 - t) + zc * t for h, zc in zip((1.0, 0.9, 0.8), (0.35, 0.55, 1.0)))
    else:
        t = min(1.0, -y * 4)
        base = tuple(h * (1 - t) + g * t for h, g in zip((1.0, 0.9, 0.8), (0.25, 0.2, 0.15)))
    return tuple(b + 30.0 * cs ** 400 for b in base)


def cube_direction(face, s, t):
    """The direction of cube-map face `face` (+X, -X, +Y, -Y, +Z, -Z) at face coordinates s, t in
    [-1, 1] (Vulkan's cube-map selection table)."""
    d = [(1, -t, -s), (-1, -t, s), (s, 1, t), (s, -1, -t), (s, -t, 1), (-s, -t, -1)][face]
    n = math.sqrt(sum(c * c for c in d))
    return tuple(c / n for c in d)


def write_cube_ktx(path, size):
    import struct
    levels = size.bit_length()
    with open(path, 'wb') as f:
        f.write(bytes([0xAB, 0x4B, 0x54, 0x58, 0x20, 0x31, 0x31, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A]))
        # HALF_FLOAT, type size 2, RGBA, RGBA16F, RGBA; a cube of `levels` mips, no key/values.
        f.write(struct.pack('<13I', 0x04030201, 0x140B, 2, 0x1908, 0x881A, 0x1908, size, size, 0, 0, 6, levels, 0))
        n = size
        for _ in range(levels):
            f.write(struct.pack('<I', n * n * 8))
            for face in range(6):
                row = bytearray()
                for y in range(n):
                    for x in range(n):
                        r, g, b = sky(cube_direction(face, 2 * (x + 0.5) / n - 1, 2 * (y + 0.5) / n - 1))
                        row += struct.pack('<4e', min(r, 60000.0), min(g, 60000.0), min(b, 60000.0), 1.0)
                f.write(row)
            n = max(1, n // 2)


def write_equirect_hdr(path, width, height):
    """Radiance RGBE, flat scanlines; row 0 looks up (+Y), column 0 along -Z turning towards +X
    (the image's centre column looks along +Z)."""
    with open(path, 'wb') as f:
        f.write(f'#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n'.encode())
        for j in range(height):
            theta = math.pi * (j + 0.5) / height
            row = bytearray()
            for i in range(width):
                phi = 2 * math.pi * (i + 0.5) / width
                d = (math.sin(theta) * math.sin(phi), math.cos(theta), -math.sin(theta) * math.cos(phi))
                rgb = sky(d)
                m = max(rgb)
                if m < 1e-32:
                    row += bytes(4)
                    continue
                e = math.frexp(m)[1]
                scale = 256.0 / (2.0 ** e)
                row += bytes([min(255, int(c * scale)) for c in rgb] + [e + 128])
            f.write(row)


def pbribl(work, out):
    models = os.path.join(work, 'vulkan-sw', 'assets', 'models')
    src = os.path.join(models, 'sphere.gltf')
    if not os.path.exists(src):
        print(f'peer_scenes: skipped h-pbribl.gltf: {src} is missing', file=sys.stderr)
        return
    with open(src) as f:
        d = json.load(f)
    prims = d['meshes'][0]['primitives']
    d['materials'], d['meshes'], d['nodes'] = [], [], []
    for i in range(10):
        rough = 1.0 - min(max(i / 10, 0.005), 1.0)
        metal = min(max(i / 10, 0.005), 1.0)
        d['materials'].append({'name': f'black {i}', 'pbrMetallicRoughness': {
            'baseColorFactor': [0.0, 0.0, 0.0, 1.0], 'metallicFactor': metal, 'roughnessFactor': rough}})
        d['meshes'].append({'name': f'sphere {i}', 'primitives': [dict(p, material=i) for p in prims]})
        d['nodes'].append({'name': f'sphere {i}', 'mesh': i, 'translation': [(i - 5) * 2.15, 0.0, 0.0]})
    d['scenes'] = [{'nodes': list(range(10))}]
    d['scene'] = 0
    pos, rot = camera_first_person((-3.75, 180.0), (0.55, 0.85, 12.0))
    d['cameras'] = [{'type': 'perspective', 'perspective': {
        'yfov': math.radians(60.0), 'aspectRatio': 1280 / 720, 'znear': 0.1, 'zfar': 256.0}}]
    d['nodes'].append({'name': 'pbribl camera', 'camera': 0, 'translation': list(pos), 'rotation': list(rot)})
    d['scenes'][0]['nodes'].append(len(d['nodes']) - 1)
    d['extensions'] = {'KHR_lights_punctual': {'lights': [
        {'type': 'point', 'name': f'light {k}', 'color': [1.0, 1.0, 1.0], 'intensity': 400.0} for k in range(4)]}}
    d['extensionsUsed'] = ['KHR_lights_punctual']
    for k, (x, z) in enumerate([(-15, -15), (-15, 15), (15, 15), (15, -15)]):
        d['nodes'].append({'name': f'light {k}', 'translation': [x, 7.5, z],
                           'extensions': {'KHR_lights_punctual': {'light': k}}})
        d['scenes'][0]['nodes'].append(len(d['nodes']) - 1)
    path = os.path.join(out, 'h-pbribl.gltf')
    with open(path, 'w') as f:
        json.dump(d, f)
    write_equirect_hdr(os.path.join(out, 'h-env.hdr'), 512, 256)
    ktx = os.path.join(work, 'vulkan-sw', 'assets', 'textures', 'hdr', 'pisa_cube.ktx')
    if not os.path.exists(ktx) or os.path.getsize(ktx) < 1024:
        os.makedirs(os.path.dirname(ktx), exist_ok=True)
        write_cube_ktx(ktx, 256)
    print(f'peer_scenes: wrote {path}, h-env.hdr and {ktx}', file=sys.stderr)


def voyager(work, out):
    src = os.path.join(work, 'vulkan-sw', 'assets', 'models', 'voyager.gltf')
    if not os.path.exists(src):
        print(f'peer_scenes: skipped f-voyager.gltf: {src} is missing', file=sys.stderr)
        return
    with open(src) as f:
        doc = json.load(f)
    # The peer loads the model with its Y flipped and draws it with an unflipped projection: the
    # two cancel, so the model is seen upright in its own frame (see the module's docstring).
    pos, rot = camera_from_lookat(-90.0, (2.5, 2.5, -7.5))
    # The light: lightPos (5, -5, 5) in the flipped frame, rotated with the view but not
    # translated, i.e. at the camera's position + F * (5, -5, 5) = + (5, 5, 5).
    light = (pos[0] + 5.0, pos[1] + 5.0, pos[2] + 5.0)
    # Towards the model's origin (the peer's light has no falloff: a directional light).
    direction = (-light[0], -light[1], -light[2])
    d = with_camera_and_light(doc, 'multisampling', 60.0, 1280 / 720, 0.1, 256.0, pos, rot, direction, 3.0)
    path = os.path.join(out, 'f-voyager-double.gltf')
    with open(path, 'w') as f:
        json.dump(d, f)
    for m in d['materials']:
        m['doubleSided'] = False
    path = os.path.join(out, 'f-voyager.gltf')
    with open(path, 'w') as f:
        json.dump(d, f)
    print(f'peer_scenes: wrote {path} and f-voyager-double.gltf (camera at {tuple(round(v, 3) for v in pos)})',
          file=sys.stderr)


def main():
    if len(sys.argv) != 2:
        sys.exit('usage: peer_scenes.py WORK')
    work = sys.argv[1]
    out = os.path.join(work, 'peers')
    os.makedirs(out, exist_ok=True)
    voyager(work, out)
    cascades(work, out)
    pbribl(work, out)


if __name__ == '__main__':
    main()
