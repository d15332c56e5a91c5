// golden case sparse_4_8_2-plan-dsp3-act4-dsp1
// 7 x 5-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module sparse_4_8_2_rom3 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [2:0] addr,
    output reg  [4:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [4:0] mem [0:6];
    initial begin
        mem[0] = 5'h1c;
        mem[1] = 5'h2;
        mem[2] = 5'h2;
        mem[3] = 5'hc;
        mem[4] = 5'h8;
        mem[5] = 5'h1a;
        mem[6] = 5'h4;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
