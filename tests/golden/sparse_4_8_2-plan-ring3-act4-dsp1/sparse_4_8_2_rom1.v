// golden case sparse_4_8_2-plan-ring3-act4-dsp1
// 7 x 6-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module sparse_4_8_2_rom1 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [2:0] addr,
    output reg  [5:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [5:0] mem [0:6];
    initial begin
        mem[0] = 6'h38;
        mem[1] = 6'h0;
        mem[2] = 6'h10;
        mem[3] = 6'h0;
        mem[4] = 6'h3e;
        mem[5] = 6'h0;
        mem[6] = 6'h6;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
