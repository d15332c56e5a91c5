// golden case tiny_tanh-plan-chain3.2b
// 9 x 6-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh_rom2 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [3:0] addr,
    output reg  [5:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [5:0] mem [0:8];
    initial begin
        mem[0] = 6'h18;
        mem[1] = 6'h3f;
        mem[2] = 6'h0;
        mem[3] = 6'h0;
        mem[4] = 6'h0;
        mem[5] = 6'h0;
        mem[6] = 6'h0;
        mem[7] = 6'h0;
        mem[8] = 6'h0;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
