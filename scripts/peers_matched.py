"""The kit's interleaved runner (peerbench.py in the peers work folder) with engine settings
matched to what the peers do, each against the same peer run as its base pair:

  <pair>-every    shadow maps (a, b, c) or probes (d, e) re-rendered every frame, as the peers do
                  (the engine's default keeps them while nothing they see changes)
  <pair>-matched  -every plus --shading lambert: the BRDF's specular lobe dropped (the peers
                  shade diffuse only); HDR, inverse-square falloff, spot cones and the automatic
                  bias stay (a, b, c)
  <pair>-unlit    a floor, not a match: --shadows off --view unlit (the base colour only: no
                  light, no shadow map, no BRDF), what the engine's frame costs before any shading
                  (a, b, c)
  b-screen        a bound, not a match: (b)'s settings on b-screen.gltf, its ground and light
                  seen straight down (every pixel shaded exactly once, 32 triangles, no spheres):
                  what (b)'s shading costs with no geometry and no partly covered pixel blocks,
                  what a path that shades each pixel once pays for a frame its geometry covers;
                  b-screen-matched the same with --shading lambert

Usage (scripts/peers.sh runs it): python3 scripts/peers_matched.py WORK ROUNDS PAIRS
"""
import os
import sys

sys.path.insert(0, sys.argv[1])
import peerbench as pb  # noqa: E402  (the kit's runner, from the work folder)

BASE = {
    'a': ('shadow_mapping', 'a-plane-4-cubes-2-spots.gltf', '1024x768',
          ['--shadow-size', '512', '--shadow-format', 'd32', '--filter', 'hw'], ['--shadow-update', 'every']),
    'b': ('shadow_mapping', 'b-54k-spot.gltf', '1280x720',
          ['--shadow-size', '2048', '--shadow-format', 'd16', '--filter', 'pcf3'], ['--shadow-update', 'every']),
    'c': ('point_shadows', 'c-point-cube-1024.gltf', '1280x720',
          ['--shadow-size', '1024', '--shadow-format', 'd32', '--filter', 'hw'], ['--shadow-update', 'every']),
    'd': ('cube_reflection', 'd-mirror-sphere-256.gltf', '1024x768',
          ['--shadows', 'off', '--face-size', '256', '--lookup', 'cube'], ['--update', 'every']),
    'e': ('cube_reflection', 'd-mirror-sphere-256.gltf', '1280x720',
          ['--shadows', 'off', '--face-size', '256', '--lookup', 'cube'], ['--update', 'every']),
}


def engine(tag, sample, gltf, size, extra):
    return lambda: pb.run_engine(tag, sample, gltf, size, extra)


for pair, (sample, gltf, size, args, every) in BASE.items():
    if pair not in pb.PAIRS:
        continue
    peer = pb.PAIRS[pair][1]
    pb.PAIRS[pair + '-every'] = (engine(f'{pair}-engine-every', sample, gltf, size, args + every), peer)
    if pair in ('a', 'b', 'c'):
        lambert = args + every + ['--shading', 'lambert']
        pb.PAIRS[pair + '-matched'] = (engine(f'{pair}-engine-matched', sample, gltf, size, lambert), peer)
        unlit = args + ['--shadows', 'off', '--view', 'unlit']
        pb.PAIRS[pair + '-unlit'] = (engine(f'{pair}-engine-unlit', sample, gltf, size, unlit), peer)

if 'b' in pb.PAIRS:
    sample, _, size, args, _ = BASE['b']
    peer = pb.PAIRS['b'][1]
    pb.PAIRS['b-screen'] = (engine('b-screen-engine', sample, 'b-screen.gltf', size, args), peer)
    pb.PAIRS['b-screen-matched'] = (
        engine('b-screen-engine-matched', sample, 'b-screen.gltf', size, args + ['--shading', 'lambert']), peer)

unknown = [p for p in sys.argv[3].split(',') if p not in pb.PAIRS]
if unknown:
    sys.exit(f"peers: unknown pair(s) {', '.join(unknown)}; known: {', '.join(sorted(pb.PAIRS))}")
sys.argv = [sys.argv[0]] + sys.argv[2:]
pb.main()
