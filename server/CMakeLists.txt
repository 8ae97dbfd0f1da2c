# server/: membrane-coordinator, the control plane (the coordinator issue). Depends on protocol/ only.
