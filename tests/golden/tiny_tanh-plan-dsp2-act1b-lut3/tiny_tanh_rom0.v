// golden case tiny_tanh-plan-dsp2-act1b-lut3
// 3 x 5-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh_rom0 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [1:0] addr,
    output reg  [4:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [4:0] mem [0:2];
    initial begin
        mem[0] = 5'h8;
        mem[1] = 5'h4;
        mem[2] = 5'h10;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
