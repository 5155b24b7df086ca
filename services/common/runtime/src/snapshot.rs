//! State a stage keeps across its own restarts, in an iceoryx2 blackboard that the
//! supervisor creates and holds, so it outlives the stage process.
//!
//! The blackboard's writer never exposes a torn value: a stage killed in the middle of
//! a save leaves the previous save readable.

use anyhow::{Result, anyhow};
use iceoryx2::port::reader::{EntryHandle, Reader};
use iceoryx2::port::writer::{EntryHandleMut, Writer};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::blackboard::PortFactory;

use crate::ipc::service_name;

/// The one key of a snapshot blackboard.
const KEY: u32 = 0;

/// Name of the simulator's snapshot.
pub const SIM_SNAPSHOT: &str = "sim-snapshot";

/// Creates the snapshot blackboard `name` holding a zeroed `T`; it lives as long as the
/// returned service does.
pub fn create<T: bytemuck::Pod + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<PortFactory<ipc::Service, u32>> {
    node.service_builder(&service_name(name)?)
        .blackboard_creator::<u32>()
        .add::<T>(KEY, T::zeroed())
        .create()
        .map_err(|e| anyhow!("creating snapshot {name}: {e:?}"))
}

/// A stage's handle on its snapshot.
pub struct Snapshot<T: bytemuck::Pod + ZeroCopySend> {
    // Fields drop in order: the entries before the ports and the ports before the service.
    read: EntryHandle<ipc::Service, u32, T>,
    write: EntryHandleMut<ipc::Service, u32, T>,
    _reader: Reader<ipc::Service, u32>,
    _writer: Writer<ipc::Service, u32>,
    _service: PortFactory<ipc::Service, u32>,
}

impl<T: bytemuck::Pod + ZeroCopySend + std::fmt::Debug> Snapshot<T> {
    /// Opens snapshot `name`; `None` when no supervisor created it (a stage run alone).
    pub fn open(node: &Node<ipc::Service>, name: &str) -> Result<Option<Self>> {
        let Ok(service) = node
            .service_builder(&service_name(name)?)
            .blackboard_opener::<u32>()
            .open()
        else {
            return Ok(None);
        };
        let reader = service
            .reader_builder()
            .create()
            .map_err(|e| anyhow!("reading snapshot {name}: {e:?}"))?;
        let writer = service
            .writer_builder()
            .create()
            .map_err(|e| anyhow!("writing snapshot {name}: {e:?}"))?;
        let read = reader
            .entry::<T>(&KEY)
            .map_err(|e| anyhow!("snapshot {name} entry: {e:?}"))?;
        let write = writer
            .entry::<T>(&KEY)
            .map_err(|e| anyhow!("snapshot {name} entry: {e:?}"))?;
        Ok(Some(Self {
            read,
            write,
            _reader: reader,
            _writer: writer,
            _service: service,
        }))
    }

    /// The last saved value (zeroed if none was saved).
    pub fn load(&self) -> T {
        *self.read.get()
    }

    /// Saves `value`, replacing the previous one atomically.
    pub fn save(&self, value: T) {
        self.write.update_with_copy(value);
    }
}
