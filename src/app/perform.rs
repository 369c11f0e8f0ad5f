//! The model's contact with the world outside: [`perform`] carries out its queued
//! effects, [`poll`] takes in the worker's news. Both feed their results back through
//! [`update`].

use super::message::{Effect, Message};
use super::model::Level;
use super::model::Model;
use super::picture::png_job;
use super::update::update;
use super::worker::Worker;
use std::path::Path;

/// Carries out the model's queued effects: commands go to the worker, pictures are
/// written in `dir` on a thread of their own (their results come back through
/// [`poll`]), and each result comes back through [`update`].
pub fn perform(m: &mut Model, worker: &Worker, dir: &Path) {
    while !m.outbox.is_empty() {
        let effects = std::mem::take(&mut m.outbox);
        for e in effects {
            match e {
                Effect::Send(c) => worker.send(c),
                Effect::WritePng => match png_job(m, dir) {
                    Ok(job) => {
                        m.say(Level::Info, format!("writing {}…", job.path.display()));
                        worker.write_aside(job);
                    }
                    Err(e) => update(m, Message::PngWritten(Err(e))),
                },
            }
        }
    }
}

/// Takes the worker's newest update (and its death, if it died), and the pictures
/// written since, into the model; true if anything arrived.
pub fn poll(m: &mut Model, worker: &Worker) -> bool {
    let mut changed = false;
    if let Some(up) = worker.take() {
        update(m, Message::Worker(Box::new(up)));
        changed = true;
    }
    while let Some(r) = worker.take_written() {
        update(m, Message::PngWritten(r));
        changed = true;
    }
    if m.dead.is_none()
        && let Some(why) = worker.dead()
    {
        update(m, Message::WorkerDied(why));
        changed = true;
    }
    changed
}
