// golden case tiny_sigmoid_exact-plan-dsp1-act1
// 4 x 6-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module tiny_sigmoid_exact_rom0 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [1:0] addr,
    output reg  [5:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [5:0] mem [0:3];
    initial begin
        mem[0] = 6'h8;
        mem[1] = 6'h3c;
        mem[2] = 6'h10;
        mem[3] = 6'h1;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
