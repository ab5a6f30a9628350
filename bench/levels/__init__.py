"""Science Birds levels the bench tunes on (`tuning-*.xml`); kept apart from the levels it evaluates on."""
