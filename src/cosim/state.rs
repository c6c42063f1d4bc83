//! FMU state: snapshots of a component, restored in place or serialised to bytes for a rollback
//! across processes.

use super::*;

impl Component {
    /// `fmi3GetFMUState`.
    pub fn get_state(&self) -> Result<ComponentSnapshot, FmiError> {
        use ComponentState::*;
        self.require(
            "get_state",
            &[
                Instantiated,
                InitializationMode,
                StepMode,
                Terminated,
                Failed,
            ],
            "any state",
        )?;
        Ok(ComponentSnapshot(Box::new(self.core.clone())))
    }

    /// `fmi3SetFMUState`: continue exactly from the snapshot.
    pub fn set_state(&mut self, s: &ComponentSnapshot) -> Result<(), FmiError> {
        if s.0.cfg.name != self.base.name {
            return Err(FmiError::State(format!(
                "the snapshot is of scenario `{}`, this component runs `{}`",
                s.0.cfg.name, self.base.name
            )));
        }
        self.core = (*s.0).clone();
        Ok(())
    }

    /// `fmi3SerializeFMUState`: a self-describing byte blob.
    pub fn serialize_state(s: &ComponentSnapshot) -> Result<Vec<u8>, FmiError> {
        let mut out = STATE_MAGIC.to_vec();
        let body = bincode::serialize(&*s.0)?;
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(&body);
        Ok(out)
    }

    /// `fmi3DeserializeFMUState`.
    pub fn deserialize_state(bytes: &[u8]) -> Result<ComponentSnapshot, FmiError> {
        if bytes.len() < 16 || &bytes[..8] != STATE_MAGIC {
            return Err(FmiError::State(
                "not an scmflow state (bad magic: made by another version or another FMU?)".into(),
            ));
        }
        let n = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
        if bytes.len() - 16 != n {
            return Err(FmiError::State(format!(
                "truncated: the header says {n} bytes, {} follow",
                bytes.len() - 16
            )));
        }
        let mut core: Core = bincode::deserialize(&bytes[16..])?;
        // A blob decodes to any lists at all. The world would refuse them at its first step;
        // checked here, a bad blob is refused by the call that brought it
        // (`World::check_read_back`, made once).
        if let Some(sim) = &mut core.sim {
            sim.check_read_back()
                .map_err(|e| FmiError::State(e.to_string()))?;
        }
        Ok(ComponentSnapshot(Box::new(core)))
    }
}
