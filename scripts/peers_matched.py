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
  f               gltf_viewer on f-voyager.gltf (scripts/peer_scenes.py: Sascha's own voyager.gltf
                  with his camera and light) at --msaa 4 against his `multisampling` at 4x (the
                  highest count lavapipe offers, which he picks), single-sided as he draws it;
                  engine alone: f-1x at --msaa 1 (what the 4 samples cost the engine here),
                  f-prepass with --depth-prepass on, f-double on f-voyager-double.gltf (the
                  file's double-sided materials, as the engine draws the file itself), and a
                  floor, f-unlit: --view unlit at 4x (the base colour only: what drawing his
                  triangles at 4 samples costs the engine before any lighting) and f-unlit-1x the
                  same at 1 sample (the ratio of the two bounds what 4 samples cost the rasteriser)
  g               cascaded_shadows on g-cascades.gltf (scripts/peer_scenes.py: his terrain and
                  five oak trees, his camera and sun) at his settings: 4 cascades of 4096², split
                  practical λ 0.95, one tap, re-rendered every frame (his sun turns), against his
                  `shadowmappingcascade`; g-cached the engine alone with its default
                  --shadow-update (the maps kept while nothing they see moves)
  h               gltf_viewer on h-pbribl.gltf with --env h-env.hdr (his ten spheres, camera and
                  four point lights; a synthetic sky on both sides, his file being absent from
                  the asset snapshot) against his `pbribl`: a static environment, filtered once
                  on both sides; h-every the engine alone re-filtering it every frame
                  (--ibl-update every: what a dynamic environment costs)

Usage (scripts/peers.sh runs it): python3 scripts/peers_matched.py WORK ROUNDS PAIRS
"""
import os
import sys

sys.path.insert(0, sys.argv[1])
import peerbench as pb  # noqa: E402  (the kit's runner, from the work folder)
import re  # noqa: E402


class _TimingLine:
    """The kit reads the engine's `wall per frame (ms, min / median over K)` line; the engine now
    prints `min / median / max over K`. This stands in for the kit's `re` and reads either."""

    def __getattr__(self, name):
        return getattr(re, name)

    @staticmethod
    def search(pattern, text, *args):
        if isinstance(pattern, str) and pattern.startswith(r'wall per frame \(ms, min / median over'):
            pattern = r'wall per frame \(ms, min / median(?: / max)? over (\d+)\): ([\d.]+) / ([\d.]+)'
        return re.search(pattern, text, *args)


pb.re = _TimingLine()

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

F = ('gltf_viewer', 'f-voyager.gltf', '1280x720', ['--shadows', 'off'])
pb.PAIRS['f'] = (engine('f-engine-msaa4', F[0], F[1], F[2], F[3] + ['--msaa', '4']),
                 lambda: pb.run_sascha('f-sascha-multisampling', 'multisampling'))
pb.PAIRS['f-1x'] = (engine('f-engine-msaa1', F[0], F[1], F[2], F[3] + ['--msaa', '1']), None)
pb.PAIRS['f-prepass'] = (engine('f-engine-msaa4-prepass', F[0], F[1], F[2], F[3] + ['--msaa', '4', '--depth-prepass', 'on']),
                         None)
pb.PAIRS['f-unlit'] = (engine('f-engine-msaa4-unlit', F[0], F[1], F[2], F[3] + ['--msaa', '4', '--view', 'unlit']), None)
pb.PAIRS['f-unlit-1x'] = (engine('f-engine-msaa1-unlit', F[0], F[1], F[2], F[3] + ['--msaa', '1', '--view', 'unlit']), None)
G = ('cascaded_shadows', 'g-cascades.gltf', '1280x720',
     ['--cascades', '4', '--shadow-size', '4096', '--shadow-format', 'd32', '--cascade-split', 'practical:0.95',
      '--filter', 'nearest'])
pb.PAIRS['g'] = (engine('g-engine', G[0], G[1], G[2], G[3] + ['--shadow-update', 'every']),
                 lambda: pb.run_sascha('g-sascha-shadowmappingcascade', 'shadowmappingcascade'))
pb.PAIRS['g-cached'] = (engine('g-engine-cached', G[0], G[1], G[2], G[3]), None)
H = ('gltf_viewer', 'h-pbribl.gltf', '1280x720', ['--shadows', 'off', '--env', os.path.join(sys.argv[1], 'peers', 'h-env.hdr')])
pb.PAIRS['h'] = (engine('h-engine', *H), lambda: pb.run_sascha('h-sascha-pbribl', 'pbribl'))
pb.PAIRS['h-every'] = (engine('h-engine-every', H[0], H[1], H[2], H[3] + ['--ibl-update', 'every']), None)
pb.PAIRS['f-double'] = (engine('f-engine-msaa4-double', F[0], 'f-voyager-double.gltf', F[2], F[3] + ['--msaa', '4']), None)

unknown = [p for p in sys.argv[3].split(',') if p not in pb.PAIRS]
if unknown:
    sys.exit(f"peers: unknown pair(s) {', '.join(unknown)}; known: {', '.join(sorted(pb.PAIRS))}")
sys.argv = [sys.argv[0]] + sys.argv[2:]
pb.main()
