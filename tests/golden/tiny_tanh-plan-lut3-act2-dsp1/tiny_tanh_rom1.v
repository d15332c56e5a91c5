// golden case tiny_tanh-plan-lut3-act2-dsp1
// 3 x 7-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh_rom1 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [1:0] addr,
    output reg  [6:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [6:0] mem [0:2];
    initial begin
        mem[0] = 7'h10;
        mem[1] = 7'h78;
        mem[2] = 7'h20;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
