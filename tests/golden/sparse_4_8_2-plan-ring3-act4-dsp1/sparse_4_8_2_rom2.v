// golden case sparse_4_8_2-plan-ring3-act4-dsp1
// 7 x 3-bit ROM (constants by phase), registered read.
`timescale 1ns / 1ps
`default_nettype none
module sparse_4_8_2_rom2 (
    input  wire                  clk,
    input  wire                  en,
    input  wire [2:0] addr,
    output reg  [2:0] q
);
    // Vivado reads rom_style "distributed"; Yosys (which defines YOSYS) spells a LUT ROM "logic".
`ifdef YOSYS
    (* rom_style = "logic" *)
`else
    (* rom_style = "distributed" *)
`endif
    reg [2:0] mem [0:6];
    initial begin
        mem[0] = 3'h0;
        mem[1] = 3'h0;
        mem[2] = 3'h4;
        mem[3] = 3'h0;
        mem[4] = 3'h0;
        mem[5] = 3'h0;
        mem[6] = 3'h0;
    end
    always @(posedge clk) begin
        if (en) q <= mem[addr];
    end
endmodule
`default_nettype wire
