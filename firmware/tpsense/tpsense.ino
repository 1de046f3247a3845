// tpsense: reads a 3D-printed capacitive touch object through one wire and reports the
// charging delay on the serial port. Settings: tpsense_config.h. Lines: ../PROTOCOL.md.
#include "tpsense_core.h"

void setup() { tp_setup(); }

void loop() { tp_loop(); }
