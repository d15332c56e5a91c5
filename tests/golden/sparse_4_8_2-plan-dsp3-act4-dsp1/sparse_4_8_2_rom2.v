// golden case sparse_4_8_2-plan-dsp3-act4-dsp1
// 2 x 4-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module sparse_4_8_2_rom2 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [0:0] addr,
    output reg  [3:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [3:0] mem [0:1];
    initial begin
        mem[0] = 4'h6;
        mem[1] = 4'hc;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
