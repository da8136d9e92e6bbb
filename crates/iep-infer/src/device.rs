//! Where a model runs.

use std::fmt;
use std::str::FromStr;

use crate::error::InferError;

/// Where a model runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Device {
    /// The CPU.
    Cpu,
    /// The CUDA device of this index.
    Cuda(usize),
}

impl Device {
    /// The first CUDA device when libtorch sees one, else the CPU.
    pub fn best_available() -> Self {
        if tch::Cuda::is_available() {
            Device::Cuda(0)
        } else {
            Device::Cpu
        }
    }

    /// This device, checked against what the linked libtorch offers.
    pub fn check(self) -> Result<Self, InferError> {
        match self {
            Device::Cpu => Ok(self),
            Device::Cuda(index) => {
                let available = usize::try_from(tch::Cuda::device_count()).unwrap_or(0);
                if index < available {
                    Ok(self)
                } else {
                    Err(InferError::CudaUnavailable { index, available })
                }
            }
        }
    }

    /// The matching `tch` device.
    pub fn to_tch(self) -> tch::Device {
        match self {
            Device::Cpu => tch::Device::Cpu,
            Device::Cuda(index) => tch::Device::Cuda(index),
        }
    }
}

impl FromStr for Device {
    type Err = InferError;

    /// `cpu`, `cuda` (device 0), `cuda:N`, or `best` ([`Device::best_available`]).
    fn from_str(name: &str) -> Result<Self, InferError> {
        let unknown = || InferError::UnknownDevice(name.to_string());
        match name.trim().to_ascii_lowercase().as_str() {
            "cpu" => Ok(Device::Cpu),
            "cuda" => Ok(Device::Cuda(0)),
            "best" => Ok(Device::best_available()),
            other => {
                let index = other.strip_prefix("cuda:").ok_or_else(unknown)?;
                index.parse().map(Device::Cuda).map_err(|_| unknown())
            }
        }
    }
}

impl fmt::Display for Device {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Device::Cpu => write!(f, "cpu"),
            Device::Cuda(index) => write!(f, "cuda:{index}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_print_back() {
        for name in ["cpu", "cuda:0", "cuda:3"] {
            assert_eq!(name.parse::<Device>().unwrap().to_string(), name);
        }
        assert_eq!(" CUDA ".parse::<Device>().unwrap(), Device::Cuda(0));
    }

    #[test]
    fn bad_names_are_errors() {
        for name in ["gpu", "cuda:", "cuda:x", "cuda:-1", ""] {
            let err = name.parse::<Device>().unwrap_err();
            assert!(err.to_string().contains("expected cpu"), "{name}: {err}");
        }
    }

    #[test]
    fn libtorch_is_linked_and_computes_on_the_best_device() {
        let device = Device::best_available().check().unwrap();
        let t = tch::Tensor::from_slice(&[1.0f32, 2.0, 3.0]).to_device(device.to_tch());
        assert_eq!(t.sum(tch::Kind::Float).double_value(&[]), 6.0);
    }

    #[test]
    fn a_cuda_device_beyond_the_count_is_refused() {
        let available = usize::try_from(tch::Cuda::device_count()).unwrap_or(0);
        let err = Device::Cuda(available).check().unwrap_err();
        assert!(matches!(err, InferError::CudaUnavailable { .. }), "{err}");
    }
}
