//! Driver workarounds: one table, computed once at device creation from the driver's
//! `driverID` (`VkPhysicalDeviceDriverProperties`) and release, logged once, and read at one
//! call site each. Each entry names the defect it avoids, the drivers it is known on, what the
//! engine does instead and what that costs; the measurements behind them are in
//! `docs/drivers.md`. A driver is matched by its ID, never by its device name (SwiftShader and
//! lavapipe are both CPU devices; only the ID tells them apart).

use ash::vk;

/// One driver defect the engine plans around.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Workaround {
    /// The fragment stage loads each uniform-block and push-constant scalar lane by lane, so
    /// the scene passes pass a draw's values as flat varyings
    /// ([`crate::passes::forward::DrawValues::Auto`]).
    FragmentUniformsPerLane,
    /// A six-view multiview pass renders a cube's faces into the wrong layers, so cube shadow
    /// maps are rendered layered (or in six passes) instead
    /// ([`super::DeviceInfo::multiview_cube_trusted`]).
    MultiviewCubeLayers,
    /// The driver takes each frame's working memory from the process's `malloc` and frees it
    /// after the frame, so glibc's thresholds are raised to keep it mapped, when the program
    /// opts in ([`super::HostHeap::Auto`]).
    CpuDriverHeapChurn,
}

/// What one entry of the table says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WorkaroundInfo {
    /// The entry.
    pub workaround: Workaround,
    /// The drivers (and releases) it applies to.
    pub drivers: &'static str,
    /// The defect.
    pub defect: &'static str,
    /// What the engine does instead, and what that costs.
    pub instead: &'static str,
}

/// The table, one row per [`Workaround`].
pub const TABLE: [WorkaroundInfo; 3] = [
    WorkaroundInfo {
        workaround: Workaround::FragmentUniformsPerLane,
        drivers: "lavapipe (MESA_LLVMPIPE) before Mesa 24.1",
        defect: "fragment shaders load uniform-block and push-constant scalars lane by lane (eight loads per eight-pixel step)",
        instead: "per-draw values reach the fragment stage as flat varyings (bit-identical), up to 16 more vec4 vertex outputs; the shadowed 1280x720 lit frame's pass 25.3-26.6 ms against 26.9-27.6 from the uniform blocks on lavapipe 22.3",
    },
    WorkaroundInfo {
        workaround: Workaround::MultiviewCubeLayers,
        drivers: "lavapipe (MESA_LLVMPIPE) before Mesa 25.0",
        defect: "a six-view multiview pass puts primitives into the wrong cube layers",
        instead: "cube shadow maps render layered (gl_Layer from the instance) or in six passes; none measured against multiview on a driver that has it right",
    },
    WorkaroundInfo {
        workaround: Workaround::CpuDriverHeapChurn,
        drivers: "lavapipe (MESA_LLVMPIPE), every release",
        defect: "each frame's vertex outputs and binned triangles are malloc'd and freed; glibc returns the freed heap top to the kernel and every frame faults it back in",
        instead: "with HostHeap::Auto (the samples and the bench opt in), glibc's trim threshold is raised to 128 MiB and its mmap threshold to 32 MiB, once per process: about 8,000 page faults and 15 ms of system time less per dense frame, peak resident set +3%",
    },
];

/// The set of workarounds a device needs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Workarounds(u32);

fn bit(w: Workaround) -> u32 {
    1 << TABLE.iter().position(|e| e.workaround == w).unwrap_or(0)
}

impl Workarounds {
    /// None.
    pub const NONE: Workarounds = Workarounds(0);

    /// The workarounds a driver needs: its `driverID` and, for Mesa drivers, its release
    /// (major, minor; None when unknown, which is taken as the oldest).
    pub fn for_driver(driver: vk::DriverId, mesa: Option<(u32, u32)>) -> Workarounds {
        let mut set = Workarounds::NONE;
        if driver == vk::DriverId::MESA_LLVMPIPE {
            let before = |v: (u32, u32)| mesa.is_none_or(|m| m < v);
            if before((24, 1)) {
                set = set.with(Workaround::FragmentUniformsPerLane);
            }
            if before((25, 0)) {
                set = set.with(Workaround::MultiviewCubeLayers);
            }
            set = set.with(Workaround::CpuDriverHeapChurn);
        }
        set
    }

    /// This set with `w`.
    pub fn with(self, w: Workaround) -> Workarounds {
        Workarounds(self.0 | bit(w))
    }

    /// This set without `w`.
    pub fn without(self, w: Workaround) -> Workarounds {
        Workarounds(self.0 & !bit(w))
    }

    /// Whether the set holds `w`.
    pub fn has(self, w: Workaround) -> bool {
        self.0 & bit(w) != 0
    }

    /// The table's entries in the set.
    pub fn entries(self) -> impl Iterator<Item = &'static WorkaroundInfo> {
        TABLE.iter().filter(move |e| self.has(e.workaround))
    }

    /// One line for logs: the entries' names, or "none".
    pub fn summary(self) -> String {
        let names: Vec<String> = self.entries().map(|e| format!("{:?}", e.workaround)).collect();
        if names.is_empty() {
            "none".into()
        } else {
            names.join(", ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_keyed_by_driver_id_and_release() {
        assert_eq!(TABLE.len(), 3);
        for (i, e) in TABLE.iter().enumerate() {
            assert_eq!(bit(e.workaround), 1 << i, "{:?} is row {i}", e.workaround);
        }
        let old = Workarounds::for_driver(vk::DriverId::MESA_LLVMPIPE, Some((22, 3)));
        assert!(old.has(Workaround::FragmentUniformsPerLane));
        assert!(old.has(Workaround::MultiviewCubeLayers));
        assert!(old.has(Workaround::CpuDriverHeapChurn));
        let mid = Workarounds::for_driver(vk::DriverId::MESA_LLVMPIPE, Some((24, 1)));
        assert!(!mid.has(Workaround::FragmentUniformsPerLane));
        assert!(mid.has(Workaround::MultiviewCubeLayers));
        let new = Workarounds::for_driver(vk::DriverId::MESA_LLVMPIPE, Some((25, 0)));
        assert_eq!(new, Workarounds::NONE.with(Workaround::CpuDriverHeapChurn));
        // Unknown release: the oldest.
        assert_eq!(Workarounds::for_driver(vk::DriverId::MESA_LLVMPIPE, None), old);
        // Other CPU drivers and GPU drivers are not lavapipe, whatever their names.
        for d in [
            vk::DriverId::GOOGLE_SWIFTSHADER,
            vk::DriverId::NVIDIA_PROPRIETARY,
            vk::DriverId::MESA_RADV,
        ] {
            assert_eq!(
                Workarounds::for_driver(d, Some((22, 3))),
                Workarounds::NONE,
                "{d:?}"
            );
        }
        assert_eq!(Workarounds::NONE.summary(), "none");
        assert_eq!(
            old.without(Workaround::CpuDriverHeapChurn).summary(),
            "FragmentUniformsPerLane, MultiviewCubeLayers"
        );
    }
}
