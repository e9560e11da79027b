"""Files in and out: TOML reading and validation (:mod:`.tomlfile`), the file schemas (:mod:`.schemas`),
loaders (:mod:`.loaders`), the presets (package data), tables (:mod:`.tables`: CSV and Parquet, streamed) and
atomic outputs (:mod:`.staging`).  No kinematics here."""
