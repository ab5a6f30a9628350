"""Session recording: every packet, case, retrieval, motion and behaviour of a session in one MCAP file,
and what reads it back (recovery of unfinished or damaged files, replay into a fresh learner, the
summary of teaching, the Foxglove layout).

Imports flow one way: `topics` (names, schemas, the JSON encoding) and `scan` at the bottom; `reader` on
them (it knows nothing of the writer); `learner_state` (what a recording holds of the learner);
`reconcile` and `recover` on the reader; `writer` (the MCAP file) on these; `session` (what a
workstation session gives the writer) on the writer; `replay` on the reader and the learner; `cli` on
top. Nothing here imports `app/`: the workstation hands the writer its session and
the speed bench its workstation."""
