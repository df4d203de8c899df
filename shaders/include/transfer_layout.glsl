// The transfer texture array's layout: the bake->render contract (docs/transfer.md).
// Coefficient i of shell s is in layer s * TRANSFER_LAYERS(K) + i / TRANSFER_CHANNELS, channel
// i % TRANSFER_CHANNELS. src/transfer/mod.rs holds these lines to its own numbers (a unit
// test reads this file), so no shader computes ceil(K/4) on its own.
#ifndef TRANSFER_LAYOUT_GLSL
#define TRANSFER_LAYOUT_GLSL
#define TRANSFER_CHANNELS 4
#define TRANSFER_LAYERS(k) (((k) + TRANSFER_CHANNELS - 1) / TRANSFER_CHANNELS)

// The array layer holding texel group j (coefficients 4j .. 4j+3) of shell s, for a layout of
// `layers` layers per shell.
uint transfer_layer(uint s, uint layers, uint j) {
    return s * layers + j;
}

// Per-shell band counts (src/transfer/shell_bands.rs): shell s keeps table[s].y layers from
// layer table[s].x, the channels past its coefficients 0. A shader with PER_SHELL declares the
// table and loops j < table[s].y; without, shell s has `layers` layers from s * layers.
#ifdef TRANSFER_SHELL_TABLE
layout(std430, set = 0, binding = TRANSFER_SHELL_TABLE) readonly buffer ShellTable { uvec2 shell_table[]; };
#endif
#endif
