//! Physical-device selection and logical-device creation.
//!
//! Selection order: an explicit request (`--device` or `ENGINE_DEVICE`: an index or a
//! case-insensitive name fragment); else, when `VK_DRIVER_FILES`/`VK_ICD_FILENAMES` name lavapipe,
//! the CPU device; else discrete, integrated, virtual, CPU. Every candidate is checked for the
//! baseline (Vulkan 1.3 with dynamic rendering, synchronization2, timeline semaphores, and
//! `VK_KHR_push_descriptor`); what a device lacks is reported by name in [`Error::Unsupported`].

use std::ffi::CStr;

use ash::vk;

use crate::error::{Error, Result, VkResultExt};

/// Optional features the engine turns on when the device has them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OptionalFeatures {
    /// `samplerAnisotropy`.
    pub sampler_anisotropy: bool,
    /// `depthClamp`.
    pub depth_clamp: bool,
    /// `depthBiasClamp`.
    pub depth_bias_clamp: bool,
    /// `imageCubeArray`.
    pub image_cube_array: bool,
    /// `geometryShader`.
    pub geometry_shader: bool,
    /// `multiview` (Vulkan 1.1).
    pub multiview: bool,
    /// `shaderOutputLayer` (`gl_Layer` from the vertex shader, Vulkan 1.2).
    pub shader_output_layer: bool,
    /// `shaderOutputViewportIndex` (Vulkan 1.2; glslang's `gl_Layer` in a vertex shader declares
    /// the capability that needs both).
    pub shader_output_viewport_index: bool,
    /// `fillModeNonSolid` (wireframe debug views).
    pub fill_mode_non_solid: bool,
    /// `sampleRateShading` (per-sample shading, the multisampling reference).
    pub sample_rate_shading: bool,
}

/// What was chosen, for logs and reports.
#[derive(Debug, Clone)]
pub struct DeviceInfo {
    /// `VkPhysicalDeviceProperties::deviceName`.
    pub name: String,
    /// Device type.
    pub device_type: vk::PhysicalDeviceType,
    /// Vendor and device IDs.
    pub vendor_id: u32,
    /// Device ID.
    pub device_id: u32,
    /// Pipeline cache UUID (keys the on-disk pipeline cache).
    pub pipeline_cache_uuid: [u8; 16],
    /// `apiVersion`.
    pub api_version: u32,
    /// Driver version string (`driverInfo`).
    pub driver: String,
    /// `driverID` (`VkPhysicalDeviceDriverProperties`): which driver this is.
    pub driver_id: vk::DriverId,
    /// The driver defects the engine plans around on this device ([`super::workarounds`]),
    /// computed once from `driver_id` and the release.
    pub workarounds: super::Workarounds,
    /// Device limits.
    pub limits: vk::PhysicalDeviceLimits,
    /// Optional features that are enabled.
    pub features: OptionalFeatures,
    /// Queue family used for everything.
    pub queue_family: u32,
    /// `timestampValidBits` of that family (0: no timestamps).
    pub timestamp_valid_bits: u32,
}

impl DeviceInfo {
    /// The sample counts per pixel the device supports for both colour and depth attachments
    /// (`framebufferColorSampleCounts` and `framebufferDepthSampleCounts`), ascending; always
    /// holds 1.
    pub fn msaa_sample_counts(&self) -> Vec<u32> {
        let both = self.limits.framebuffer_color_sample_counts & self.limits.framebuffer_depth_sample_counts;
        (0..7)
            .map(|b| 1u32 << b)
            .filter(|&c| c == 1 || both.contains(vk::SampleCountFlags::from_raw(c)))
            .collect()
    }

    /// Whether this is Mesa's CPU driver (lavapipe), by `driverID`.
    pub fn is_lavapipe(&self) -> bool {
        self.driver_id == vk::DriverId::MESA_LLVMPIPE
    }

    /// The Mesa release of a Mesa driver: (major, minor), read from `driverInfo`
    /// ("Mesa 25.0.7-2 ..."), since lavapipe's `driverVersion` does not carry it (22.3 reports
    /// 0.0.1). None for other drivers.
    pub fn mesa_version(&self) -> Option<(u32, u32)> {
        mesa_release(self.driver_id, &self.driver)
    }

    /// Whether the driver's fragment shaders load each uniform-block and push-constant scalar
    /// lane by lane ([`super::Workaround::FragmentUniformsPerLane`]): the scene passes then pass
    /// per-draw values as flat varyings ([`crate::passes::forward::DrawValues`]).
    pub fn fragment_uniforms_per_lane(&self) -> bool {
        self.workarounds.has(super::Workaround::FragmentUniformsPerLane)
    }

    /// Why this device's driver is on the list of those found to render a six-view multiview
    /// cube wrong ([`super::Workaround::MultiviewCubeLayers`]), or None. `tests/shadows.rs`
    /// checks both sides of the list: a listed driver that gets it right, or a trusted one that
    /// gets it wrong, fails.
    pub fn multiview_quirk(&self) -> Option<&'static str> {
        self.workarounds
            .entries()
            .find(|e| e.workaround == super::Workaround::MultiviewCubeLayers)
            .map(|e| e.defect)
    }

    /// Whether a six-view multiview pass can be trusted to render a cube: the device has
    /// `multiview` and its driver has no [`DeviceInfo::multiview_quirk`].
    /// `ENGINE_TRUST_MULTIVIEW=1` lifts the list (to test a driver), `=0` distrusts every driver.
    pub fn multiview_cube_trusted(&self) -> bool {
        if !self.features.multiview {
            return false;
        }
        match std::env::var("ENGINE_TRUST_MULTIVIEW").ok().as_deref() {
            Some("1") => true,
            Some("0") => false,
            _ => self.multiview_quirk().is_none(),
        }
    }
}

/// The (major, minor) release in a Mesa driver's `driverInfo`; None for other drivers.
fn mesa_release(id: vk::DriverId, info: &str) -> Option<(u32, u32)> {
    let mesa = [
        vk::DriverId::MESA_LLVMPIPE,
        vk::DriverId::MESA_RADV,
        vk::DriverId::INTEL_OPEN_SOURCE_MESA,
        vk::DriverId::MESA_TURNIP,
        vk::DriverId::MESA_V3DV,
        vk::DriverId::MESA_PANVK,
        vk::DriverId::MESA_VENUS,
        vk::DriverId::MESA_DOZEN,
        vk::DriverId::MESA_NVK,
        vk::DriverId::IMAGINATION_OPEN_SOURCE_MESA,
    ];
    if !mesa.contains(&id) {
        return None;
    }
    let rest = info.split("Mesa ").nth(1)?;
    let mut it = rest.split(|c: char| !c.is_ascii_digit());
    let major = it.next()?.parse().ok()?;
    let minor = it.next()?.parse().ok()?;
    Some((major, minor))
}

pub(crate) struct Selected {
    pub physical: vk::PhysicalDevice,
    pub info: DeviceInfo,
}

fn type_rank(t: vk::PhysicalDeviceType, prefer_cpu: bool) -> u32 {
    match t {
        vk::PhysicalDeviceType::CPU if prefer_cpu => 0,
        vk::PhysicalDeviceType::DISCRETE_GPU => 1,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 2,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 3,
        vk::PhysicalDeviceType::CPU => 4,
        _ => 5,
    }
}

/// Checks the baseline on one device. `Err` lists what is missing.
fn check(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    extra: &[&CStr],
    features: &[&str],
) -> std::result::Result<Selected, String> {
    // SAFETY: `pd` was enumerated from this instance; these are plain queries.
    let props = unsafe { instance.get_physical_device_properties(pd) };
    let name = props
        .device_name_as_c_str()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut missing = Vec::new();
    if props.api_version < vk::API_VERSION_1_3 {
        missing.push(format!(
            "Vulkan 1.3 (device is {}.{})",
            vk::api_version_major(props.api_version),
            vk::api_version_minor(props.api_version)
        ));
    }
    // SAFETY: as above.
    let exts = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let has_ext = |n: &CStr| exts.iter().any(|e| e.extension_name_as_c_str().ok() == Some(n));
    if !has_ext(ash::khr::push_descriptor::NAME) {
        missing.push("VK_KHR_push_descriptor".into());
    }
    for &name in extra {
        if !has_ext(name) {
            missing.push(name.to_string_lossy().into_owned());
        }
    }
    let mut f11 = vk::PhysicalDeviceVulkan11Features::default();
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut f13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut f2 = vk::PhysicalDeviceFeatures2::default()
        .push_next(&mut f11)
        .push_next(&mut f12)
        .push_next(&mut f13);
    if props.api_version >= vk::API_VERSION_1_3 {
        // SAFETY: the chain holds structs the 1.3 device knows; all live across the call.
        unsafe { instance.get_physical_device_features2(pd, &mut f2) };
    }
    let mut base = f2.features;
    for &name in features {
        if *core_feature(name)?(&mut base) == 0 {
            missing.push(format!("feature {name}"));
        }
    }
    if f13.dynamic_rendering == 0 {
        missing.push("dynamicRendering".into());
    }
    if f13.synchronization2 == 0 {
        missing.push("synchronization2".into());
    }
    if f12.timeline_semaphore == 0 {
        missing.push("timelineSemaphore".into());
    }
    // SAFETY: plain query.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let family = families.iter().position(|f| {
        f.queue_flags
            .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
    });
    if family.is_none() {
        missing.push("a queue family with graphics and compute".into());
    }
    if !missing.is_empty() {
        return Err(format!("{name}: missing {}", missing.join(", ")));
    }
    let family = family.unwrap_or(0);
    let mut driver_props = vk::PhysicalDeviceDriverProperties::default();
    let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver_props);
    // SAFETY: driver properties are core in 1.2; the chain lives across the call.
    unsafe { instance.get_physical_device_properties2(pd, &mut p2) };
    let driver = driver_props
        .driver_info_as_c_str()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let driver_id = driver_props.driver_id;
    let workarounds = super::Workarounds::for_driver(driver_id, mesa_release(driver_id, &driver));
    let mut features = OptionalFeatures {
        sampler_anisotropy: base.sampler_anisotropy != 0,
        depth_clamp: base.depth_clamp != 0,
        depth_bias_clamp: base.depth_bias_clamp != 0,
        image_cube_array: base.image_cube_array != 0,
        geometry_shader: base.geometry_shader != 0,
        multiview: f11.multiview != 0,
        shader_output_layer: f12.shader_output_layer != 0,
        shader_output_viewport_index: f12.shader_output_viewport_index != 0,
        fill_mode_non_solid: base.fill_mode_non_solid != 0,
        sample_rate_shading: base.sample_rate_shading != 0,
    };
    features.mask(&disabled_features()?)?;
    Ok(Selected {
        physical: pd,
        info: DeviceInfo {
            name,
            device_type: props.device_type,
            vendor_id: props.vendor_id,
            device_id: props.device_id,
            pipeline_cache_uuid: props.pipeline_cache_uuid,
            api_version: props.api_version,
            driver,
            driver_id,
            workarounds,
            limits: props.limits,
            features,
            queue_family: family as u32,
            timestamp_valid_bits: families[family].timestamp_valid_bits,
        },
    })
}

/// `ENGINE_DISABLE_FEATURES`: optional features to treat as absent (comma-separated Vulkan
/// names, e.g. `shaderOutputLayer,multiview`), to run the fallback paths a device without them
/// takes on a device that has them.
fn disabled_features() -> std::result::Result<Vec<String>, String> {
    Ok(std::env::var("ENGINE_DISABLE_FEATURES")
        .unwrap_or_default()
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect())
}

impl OptionalFeatures {
    /// The optional features by their Vulkan names.
    pub const NAMES: &'static [&'static str] = &[
        "samplerAnisotropy",
        "depthClamp",
        "depthBiasClamp",
        "imageCubeArray",
        "geometryShader",
        "multiview",
        "shaderOutputLayer",
        "shaderOutputViewportIndex",
        "fillModeNonSolid",
        "sampleRateShading",
    ];

    /// Turns off the features named in `names` (Vulkan names); an unknown name is an error.
    pub fn mask(&mut self, names: &[String]) -> std::result::Result<(), String> {
        for n in names {
            let f = match n.as_str() {
                "samplerAnisotropy" => &mut self.sampler_anisotropy,
                "depthClamp" => &mut self.depth_clamp,
                "depthBiasClamp" => &mut self.depth_bias_clamp,
                "imageCubeArray" => &mut self.image_cube_array,
                "geometryShader" => &mut self.geometry_shader,
                "multiview" => &mut self.multiview,
                "shaderOutputLayer" => &mut self.shader_output_layer,
                "shaderOutputViewportIndex" => &mut self.shader_output_viewport_index,
                "fillModeNonSolid" => &mut self.fill_mode_non_solid,
                "sampleRateShading" => &mut self.sample_rate_shading,
                _ => {
                    return Err(format!(
                        "ENGINE_DISABLE_FEATURES: unknown feature `{n}` (known: {})",
                        Self::NAMES.join(", ")
                    ))
                }
            };
            *f = false;
        }
        Ok(())
    }
}

/// Vulkan 1.0 core features a caller can ask for by name ([`super::ContextDesc::device_features`]).
type FeatureField = fn(&mut vk::PhysicalDeviceFeatures) -> &mut vk::Bool32;
const CORE_FEATURES: &[(&str, FeatureField)] = &[
    ("robustBufferAccess", |f| &mut f.robust_buffer_access),
    ("fullDrawIndexUint32", |f| &mut f.full_draw_index_uint32),
    ("imageCubeArray", |f| &mut f.image_cube_array),
    ("independentBlend", |f| &mut f.independent_blend),
    ("geometryShader", |f| &mut f.geometry_shader),
    ("tessellationShader", |f| &mut f.tessellation_shader),
    ("sampleRateShading", |f| &mut f.sample_rate_shading),
    ("dualSrcBlend", |f| &mut f.dual_src_blend),
    ("logicOp", |f| &mut f.logic_op),
    ("multiDrawIndirect", |f| &mut f.multi_draw_indirect),
    ("drawIndirectFirstInstance", |f| {
        &mut f.draw_indirect_first_instance
    }),
    ("depthClamp", |f| &mut f.depth_clamp),
    ("depthBiasClamp", |f| &mut f.depth_bias_clamp),
    ("fillModeNonSolid", |f| &mut f.fill_mode_non_solid),
    ("depthBounds", |f| &mut f.depth_bounds),
    ("wideLines", |f| &mut f.wide_lines),
    ("largePoints", |f| &mut f.large_points),
    ("alphaToOne", |f| &mut f.alpha_to_one),
    ("multiViewport", |f| &mut f.multi_viewport),
    ("samplerAnisotropy", |f| &mut f.sampler_anisotropy),
    ("textureCompressionETC2", |f| &mut f.texture_compression_etc2),
    ("textureCompressionASTC_LDR", |f| {
        &mut f.texture_compression_astc_ldr
    }),
    ("textureCompressionBC", |f| &mut f.texture_compression_bc),
    ("occlusionQueryPrecise", |f| &mut f.occlusion_query_precise),
    ("pipelineStatisticsQuery", |f| &mut f.pipeline_statistics_query),
    ("vertexPipelineStoresAndAtomics", |f| {
        &mut f.vertex_pipeline_stores_and_atomics
    }),
    ("fragmentStoresAndAtomics", |f| &mut f.fragment_stores_and_atomics),
    ("shaderTessellationAndGeometryPointSize", |f| {
        &mut f.shader_tessellation_and_geometry_point_size
    }),
    ("shaderImageGatherExtended", |f| {
        &mut f.shader_image_gather_extended
    }),
    ("shaderStorageImageExtendedFormats", |f| {
        &mut f.shader_storage_image_extended_formats
    }),
    ("shaderStorageImageMultisample", |f| {
        &mut f.shader_storage_image_multisample
    }),
    ("shaderStorageImageReadWithoutFormat", |f| {
        &mut f.shader_storage_image_read_without_format
    }),
    ("shaderStorageImageWriteWithoutFormat", |f| {
        &mut f.shader_storage_image_write_without_format
    }),
    ("shaderUniformBufferArrayDynamicIndexing", |f| {
        &mut f.shader_uniform_buffer_array_dynamic_indexing
    }),
    ("shaderSampledImageArrayDynamicIndexing", |f| {
        &mut f.shader_sampled_image_array_dynamic_indexing
    }),
    ("shaderStorageBufferArrayDynamicIndexing", |f| {
        &mut f.shader_storage_buffer_array_dynamic_indexing
    }),
    ("shaderStorageImageArrayDynamicIndexing", |f| {
        &mut f.shader_storage_image_array_dynamic_indexing
    }),
    ("shaderClipDistance", |f| &mut f.shader_clip_distance),
    ("shaderCullDistance", |f| &mut f.shader_cull_distance),
    ("shaderFloat64", |f| &mut f.shader_float64),
    ("shaderInt64", |f| &mut f.shader_int64),
    ("shaderInt16", |f| &mut f.shader_int16),
    ("shaderResourceResidency", |f| &mut f.shader_resource_residency),
    ("shaderResourceMinLod", |f| &mut f.shader_resource_min_lod),
    ("sparseBinding", |f| &mut f.sparse_binding),
    ("variableMultisampleRate", |f| &mut f.variable_multisample_rate),
    ("inheritedQueries", |f| &mut f.inherited_queries),
];

/// The field of core feature `name`, or an error listing the known names.
fn core_feature(name: &str) -> std::result::Result<FeatureField, String> {
    CORE_FEATURES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, f)| *f)
        .ok_or_else(|| {
            format!(
                "unknown device feature `{name}` (Vulkan 1.0 core feature names: {})",
                CORE_FEATURES
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// Picks a physical device as described in the module docs.
pub(crate) fn select(
    instance: &ash::Instance,
    request: Option<&str>,
    extra: &[&CStr],
    features: &[&str],
) -> Result<Selected> {
    for &name in features {
        core_feature(name).map_err(Error::Invalid)?;
    }
    // A misspelt feature switch is an error before any device is looked at.
    let mut probe = OptionalFeatures::default();
    probe
        .mask(&disabled_features().map_err(Error::Invalid)?)
        .map_err(Error::Invalid)?;
    // SAFETY: plain query on a live instance.
    let devices = unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    if devices.is_empty() {
        return Err(Error::Unsupported(
            "no Vulkan device found (for a CPU device: apt-get install mesa-vulkan-drivers)".into(),
        ));
    }
    let env_request = std::env::var("ENGINE_DEVICE").ok().filter(|s| !s.is_empty());
    let request = request.map(str::to_string).or(env_request);
    let driver_files = std::env::var("VK_DRIVER_FILES")
        .or_else(|_| std::env::var("VK_ICD_FILENAMES"))
        .unwrap_or_default();
    let prefer_cpu = driver_files.contains("lvp");

    let mut candidates = Vec::new();
    let mut rejected = Vec::new();
    for (i, &pd) in devices.iter().enumerate() {
        match check(instance, pd, extra, features) {
            Ok(s) => candidates.push((i, s)),
            Err(why) => rejected.push(why),
        }
    }
    if let Some(req) = request {
        let lower = req.to_lowercase();
        let by_index = req.parse::<usize>().ok();
        // SAFETY: plain query.
        let names: Vec<String> = devices
            .iter()
            .map(|&pd| {
                let p = unsafe { instance.get_physical_device_properties(pd) };
                p.device_name_as_c_str()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            })
            .collect();
        let hit = devices.iter().enumerate().position(|(i, _)| {
            by_index == Some(i) || (by_index.is_none() && names[i].to_lowercase().contains(&lower))
        });
        let Some(hit) = hit else {
            return Err(Error::Unsupported(format!(
                "no device matches `{req}`; devices: {}",
                names
                    .iter()
                    .enumerate()
                    .map(|(i, n)| format!("{i}: {n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        };
        return match candidates.into_iter().find(|(i, _)| *i == hit) {
            Some((_, s)) => Ok(s),
            None => Err(Error::Unsupported(
                check(instance, devices[hit], extra, features)
                    .err()
                    .unwrap_or_default(),
            )),
        };
    }
    candidates.sort_by_key(|(i, s)| (type_rank(s.info.device_type, prefer_cpu), *i));
    match candidates.into_iter().next() {
        Some((_, s)) => Ok(s),
        None => Err(Error::Unsupported(format!(
            "no device meets the baseline: {}",
            rejected.join("; ")
        ))),
    }
}

/// Creates the logical device with the baseline and every available optional feature.
pub(crate) fn create_device(
    instance: &ash::Instance,
    sel: &Selected,
    extra: &[&CStr],
    features: &[&str],
) -> Result<(ash::Device, vk::Queue)> {
    let f = sel.info.features;
    let priorities = [1.0f32];
    let queue_info = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(sel.info.queue_family)
        .queue_priorities(&priorities)];
    let mut base = vk::PhysicalDeviceFeatures::default()
        .sampler_anisotropy(f.sampler_anisotropy)
        .depth_clamp(f.depth_clamp)
        .depth_bias_clamp(f.depth_bias_clamp)
        .image_cube_array(f.image_cube_array)
        .geometry_shader(f.geometry_shader)
        .fill_mode_non_solid(f.fill_mode_non_solid)
        .sample_rate_shading(f.sample_rate_shading);
    // The caller's features (checked against the device in `check`).
    for &name in features {
        if let Ok(field) = core_feature(name) {
            *field(&mut base) = vk::TRUE;
        }
    }
    let mut f11 = vk::PhysicalDeviceVulkan11Features::default().multiview(f.multiview);
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default()
        .timeline_semaphore(true)
        .shader_output_layer(f.shader_output_layer)
        .shader_output_viewport_index(f.shader_output_viewport_index);
    let mut f13 = vk::PhysicalDeviceVulkan13Features::default()
        .dynamic_rendering(true)
        .synchronization2(true)
        .maintenance4(true);
    // maintenance4 is required by Vulkan 1.3, so it is always present.
    let mut exts = vec![ash::khr::push_descriptor::NAME.as_ptr()];
    exts.extend(
        extra
            .iter()
            .map(|n| n.as_ptr())
            .filter(|p| *p != ash::khr::push_descriptor::NAME.as_ptr()),
    );
    let info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queue_info)
        .enabled_extension_names(&exts)
        .enabled_features(&base)
        .push_next(&mut f11)
        .push_next(&mut f12)
        .push_next(&mut f13);
    // SAFETY: the selected device supports every enabled feature (checked in `check`); all
    // pointers refer to locals alive across the call.
    let device = unsafe { instance.create_device(sel.physical, &info, None) }.vk("vkCreateDevice")?;
    // SAFETY: one queue was requested from this family.
    let queue = unsafe { device.get_device_queue(sel.info.queue_family, 0) };
    Ok((device, queue))
}
