//! Instance creation: the validation layer with synchronization validation, and a debug-utils
//! messenger that counts errors and warnings for its context.
//!
//! The messenger is also chained into `VkInstanceCreateInfo`, so messages from instance creation
//! and destruction are counted too.

use std::ffi::{c_void, CStr, CString};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use ash::vk;

use crate::error::{Error, Result, VkResultExt};

/// Message IDs the engine does not count, each a documented validation-layer bug. Empty: every
/// message counts. Add an entry only with a comment naming the layer version and the defect.
pub const ALLOWED_MESSAGE_IDS: &[&str] = &[];

/// Counts and keeps the validation messages of one context.
#[derive(Default)]
pub struct Messages {
    errors: AtomicU32,
    warnings: AtomicU32,
    log: Mutex<Vec<String>>,
}

/// Upper bound on stored message texts (counts keep going).
const MAX_STORED: usize = 256;

impl Messages {
    /// Number of error messages so far.
    pub fn errors(&self) -> u32 {
        self.errors.load(Ordering::SeqCst)
    }
    /// Number of warning messages so far.
    pub fn warnings(&self) -> u32 {
        self.warnings.load(Ordering::SeqCst)
    }
    /// The stored messages (up to 256), oldest first.
    pub fn texts(&self) -> Vec<String> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
    /// Ok when nothing was reported, else [`Error::Validation`] with the first message.
    pub fn check(&self) -> Result<()> {
        let (errors, warnings) = (self.errors(), self.warnings());
        if errors == 0 && warnings == 0 {
            return Ok(());
        }
        Err(Error::Validation {
            errors,
            warnings,
            first: self.texts().into_iter().next().unwrap_or_default(),
        })
    }
    fn record(&self, severity: vk::DebugUtilsMessageSeverityFlagsEXT, text: String) {
        if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
            self.errors.fetch_add(1, Ordering::SeqCst);
            log::error!("{text}");
        } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
            self.warnings.fetch_add(1, Ordering::SeqCst);
            log::warn!("{text}");
        } else {
            log::debug!("{text}");
            return;
        }
        if let Ok(mut log) = self.log.lock() {
            if log.len() < MAX_STORED {
                log.push(text);
            }
        }
    }
}

unsafe extern "system" fn messenger_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: `user` is the `Messages` pointer registered with this messenger; the Arc it came
    // from outlives the messenger (the instance wrapper destroys the messenger before dropping it).
    // `data` is valid for the duration of the callback, per the Vulkan spec.
    let (messages, data) = unsafe { (&*(user as *const Messages), &*data) };
    let id = if data.p_message_id_name.is_null() {
        String::new()
    } else {
        // SAFETY: non-null, NUL-terminated by the spec.
        unsafe { CStr::from_ptr(data.p_message_id_name) }
            .to_string_lossy()
            .into_owned()
    };
    if ALLOWED_MESSAGE_IDS.contains(&id.as_str()) {
        return vk::FALSE;
    }
    let text = if data.p_message.is_null() {
        String::new()
    } else {
        // SAFETY: non-null, NUL-terminated by the spec.
        unsafe { CStr::from_ptr(data.p_message) }
            .to_string_lossy()
            .into_owned()
    };
    messages.record(severity, format!("[{types:?}] {id}: {text}"));
    vk::FALSE
}

/// The loader, the instance and (with validation) the messenger.
pub(crate) struct InstanceParts {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub debug_utils: Option<ash::ext::debug_utils::Instance>,
    pub messenger: vk::DebugUtilsMessengerEXT,
    pub messages: Arc<Messages>,
    pub validation: bool,
}

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

pub(crate) fn create_instance(app_name: &str, validation: bool, extra: &[&CStr]) -> Result<InstanceParts> {
    // `ENGINE_VULKAN_LOADER`: a loader library to use instead of the system's libvulkan.
    let loader = std::env::var_os("ENGINE_VULKAN_LOADER").filter(|s| !s.is_empty());
    let entry = match &loader {
        // SAFETY: loading the named Vulkan loader runs its initialisers; nothing else is loaded.
        Some(path) => unsafe { ash::Entry::load_from(path) },
        // SAFETY: loading the system Vulkan loader runs its initialisers; nothing else is loaded.
        None => unsafe { ash::Entry::load() },
    }
    .map_err(|e| {
        let which = loader
            .as_ref()
            .map(|p| format!("{} (ENGINE_VULKAN_LOADER)", std::path::Path::new(p).display()))
            .unwrap_or_else(|| "libvulkan.so.1".into());
        Error::Loader(format!(
            "{which}: {e} (install libvulkan1 and a driver, e.g. mesa-vulkan-drivers for lavapipe)"
        ))
    })?;
    // SAFETY: plain query through a loaded entry.
    let api = unsafe { entry.try_enumerate_instance_version() }
        .vk("vkEnumerateInstanceVersion")?
        .unwrap_or(vk::API_VERSION_1_0);
    if api < vk::API_VERSION_1_3 {
        return Err(Error::Unsupported(format!(
            "the Vulkan loader is version {}.{}, 1.3 is required",
            vk::api_version_major(api),
            vk::api_version_minor(api)
        )));
    }
    // SAFETY: plain queries through a loaded entry.
    let layers =
        unsafe { entry.enumerate_instance_layer_properties() }.vk("vkEnumerateInstanceLayerProperties")?;
    // SAFETY: as above.
    let extensions = unsafe { entry.enumerate_instance_extension_properties(None) }
        .vk("vkEnumerateInstanceExtensionProperties")?;
    let has_layer = layers
        .iter()
        .any(|l| l.layer_name_as_c_str().ok() == Some(VALIDATION_LAYER));
    let has_debug_utils = extensions
        .iter()
        .any(|e| e.extension_name_as_c_str().ok() == Some(ash::ext::debug_utils::NAME));
    if validation && !has_layer {
        return Err(Error::Unsupported(
            "VK_LAYER_KHRONOS_validation is not installed (apt-get install vulkan-validationlayers)".into(),
        ));
    }

    let app = CString::new(app_name).unwrap_or_else(|_| c"texmap".to_owned());
    let app_info = vk::ApplicationInfo::default()
        .application_name(&app)
        .engine_name(c"texmap")
        .api_version(vk::API_VERSION_1_3);
    let mut layer_names = Vec::new();
    let mut ext_names = Vec::new();
    if validation {
        layer_names.push(VALIDATION_LAYER.as_ptr());
    }
    // Debug utils give object names and labels even without validation.
    if has_debug_utils || validation {
        ext_names.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    for &name in extra {
        if !extensions
            .iter()
            .any(|e| e.extension_name_as_c_str().ok() == Some(name))
        {
            return Err(Error::Unsupported(format!(
                "the Vulkan loader has no instance extension {}",
                name.to_string_lossy()
            )));
        }
        if !ext_names.contains(&name.as_ptr()) {
            ext_names.push(name.as_ptr());
        }
    }
    let messages = Arc::new(Messages::default());
    let enabled_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);
    let mut messenger_info = messenger_create_info(&messages);
    let mut info = vk::InstanceCreateInfo::default()
        .application_info(&app_info)
        .enabled_layer_names(&layer_names)
        .enabled_extension_names(&ext_names);
    if validation {
        info = info.push_next(&mut features).push_next(&mut messenger_info);
    }
    // SAFETY: every pointer in `info` refers to locals that live until the call returns.
    let instance = match unsafe { entry.create_instance(&info, None) } {
        Ok(i) => i,
        // The loader found no driver at all (or none that speaks 1.3).
        Err(vk::Result::ERROR_INCOMPATIBLE_DRIVER) => {
            return Err(Error::Unsupported(
                "no Vulkan driver found (vkCreateInstance: ERROR_INCOMPATIBLE_DRIVER); for a CPU driver: apt-get install mesa-vulkan-drivers, and check VK_DRIVER_FILES".into(),
            ))
        }
        Err(e) => return Err(Error::vk("vkCreateInstance", e)),
    };
    let mut parts = InstanceParts {
        debug_utils: None,
        messenger: vk::DebugUtilsMessengerEXT::null(),
        entry,
        instance,
        messages,
        validation,
    };
    if !ext_names.is_empty() {
        let du = ash::ext::debug_utils::Instance::new(&parts.entry, &parts.instance);
        if validation {
            let info = messenger_create_info(&parts.messages);
            // SAFETY: the instance enabled VK_EXT_debug_utils; the user data (the Messages Arc
            // held by `parts`) outlives the messenger, which `destroy` removes first.
            parts.messenger = unsafe { du.create_debug_utils_messenger(&info, None) }
                .vk("vkCreateDebugUtilsMessengerEXT")?;
        }
        parts.debug_utils = Some(du);
    }
    Ok(parts)
}

fn messenger_create_info(messages: &Arc<Messages>) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(messenger_callback))
        .user_data(Arc::as_ptr(messages) as *mut c_void)
}

impl InstanceParts {
    /// Destroys the messenger and the instance. Called once, after the device is gone.
    pub(crate) fn destroy(&mut self) {
        if let Some(du) = &self.debug_utils {
            if self.messenger != vk::DebugUtilsMessengerEXT::null() {
                // SAFETY: created from this instance; no other thread uses it at teardown.
                unsafe { du.destroy_debug_utils_messenger(self.messenger, None) };
                self.messenger = vk::DebugUtilsMessengerEXT::null();
            }
        }
        // SAFETY: every child object (device, messenger) has been destroyed.
        unsafe { self.instance.destroy_instance(None) };
    }
}
