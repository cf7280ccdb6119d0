"""Where and how an experiment's runs execute: here, in local processes or on Ray (`parallel`), journaled
run by run so that an interrupted experiment resumes where it stopped (`journal`, `execution`)."""
