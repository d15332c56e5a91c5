// golden case tiny_sigmoid_exact-plan-dsp1-act1
// Model tiny_sigmoid_exact (hash dfcbdcb0a99d2904), target xc7z020clg400-1, scheduled for 200 MHz.
// LATENCY = 14 cycles, II = 4 cycle(s): a vector taken at cycle t (in_valid && in_ready)
// appears at t + LATENCY with out_valid high; a new vector can be taken every II cycles.
// in_data: 1 x UQ6.3 (6 bits each, element 0 in the least significant bits).
// out_data: 4 x ap_ufixed<8,0,AP_RND_CONV,AP_SAT> (8 bits each, element 0 in the least significant bits).
`timescale 1ns / 1ps
`default_nettype none
module tiny_sigmoid_exact (
    input  wire                  clk,
    input  wire                  rst,
    input  wire                  in_valid,
    output wire                  in_ready,
    input  wire [5:0] in_data,
    output reg                   out_valid,
    output wire [31:0] out_data
);
    // ---- valid pipe: tap k is high k cycles after a vector was taken ----
    wire n_accept = in_valid & in_ready;
    reg [13:1] n_vp;
    always @(posedge clk) begin
        if (rst) n_vp <= 13'd0;
        else n_vp <= {n_vp[12:1], n_accept};
    end
    assign in_ready = ~rst & ~(|n_vp[3:1]);
    always @(posedge clk) begin
        if (rst) out_valid <= 1'b0;
        else out_valid <= n_vp[13];
    end

    // ---- datapath ----
    wire [5:0] n0_in0 = in_data[5:0];
    reg [5:0] n1_in0_q;
    always @(posedge clk) if (rst) n1_in0_q <= 6'd0; else if (n_accept) n1_in0_q <= $signed(n0_in0);
    wire signed [6:0] n2_fc1_d0_xm = ({7{(n_vp[1] | n_vp[2] | n_vp[3] | n_vp[4])}} & {{1{1'b0}}, n1_in0_q});
    reg signed [6:0] n3_fc1_d0_xr;
    always @(posedge clk) if (rst) n3_fc1_d0_xr <= 7'd0; else n3_fc1_d0_xr <= n2_fc1_d0_xm;
    wire [1:0] n4_fc1_phase = {(n_vp[3] | n_vp[4]), (n_vp[2] | n_vp[4])};
    wire signed [5:0] n5_fc1_d0_wr;
    tiny_sigmoid_exact_rom0 u_n5_fc1_d0_wr (.clk(clk), .en(1'b1), .addr(n4_fc1_phase), .q(n5_fc1_d0_wr));
    wire signed [10:0] n6_fc1_d0_m = $signed({{4{n3_fc1_d0_xr[6]}}, n3_fc1_d0_xr}) * $signed({{5{n5_fc1_d0_wr[5]}}, n5_fc1_d0_wr});
    wire signed [0:0] n7_fc1_d0_b0 = $signed(1'h0);
    wire signed [7:0] n8_fc1_d0_b1 = $signed(8'h40);
    wire signed [8:0] n9_fc1_d0_b2 = $signed(9'h140);
    wire signed [6:0] n10_fc1_d0_b3 = $signed(7'h20);
    wire [0:0] n11_fc1_d0_one = 1'h1;
    wire [0:0] n12_fc1_d0_startm = ({1{(n_vp[1] | n_vp[2] | n_vp[3] | n_vp[4])}} & n11_fc1_d0_one);
    reg [0:0] n13_fc1_d0_start;
    always @(posedge clk) if (rst) n13_fc1_d0_start <= 1'd0; else n13_fc1_d0_start <= $signed(n12_fc1_d0_startm);
    wire signed [8:0] n14_fc1_d0_biasm = ({9{n_vp[1]}} & {{8{n7_fc1_d0_b0[0]}}, n7_fc1_d0_b0}) | ({9{n_vp[2]}} & {{1{n8_fc1_d0_b1[7]}}, n8_fc1_d0_b1}) | ({9{n_vp[3]}} & n9_fc1_d0_b2) | ({9{n_vp[4]}} & {{2{n10_fc1_d0_b3[6]}}, n10_fc1_d0_b3});
    reg signed [8:0] n15_fc1_d0_bias;
    always @(posedge clk) if (rst) n15_fc1_d0_bias <= 9'd0; else n15_fc1_d0_bias <= n14_fc1_d0_biasm;
    wire signed [10:0] n16_fc1_d0_fb = n13_fc1_d0_start ? {{2{n15_fc1_d0_bias[8]}}, n15_fc1_d0_bias} : n18_fc1_d0_acc;
    wire signed [10:0] n17_fc1_d0_s = n6_fc1_d0_m + n16_fc1_d0_fb;
    reg signed [10:0] n18_fc1_d0_acc;
    always @(posedge clk) if (rst) n18_fc1_d0_acc <= 11'd0; else n18_fc1_d0_acc <= n17_fc1_d0_s;
    wire signed [10:0] n19_fc1_d0_r_q = n18_fc1_d0_acc;
    wire signed [10:0] n19_fc1_d0_r = n19_fc1_d0_r_q[10:0];
    reg signed [10:0] n20_fc1_u0_st;
    always @(posedge clk) if (n_vp[3]) n20_fc1_u0_st <= n19_fc1_d0_r;
    reg signed [10:0] n21_fc1_y0;
    always @(posedge clk) if (rst) n21_fc1_y0 <= 11'd0; else if (n_vp[6]) n21_fc1_y0 <= n20_fc1_u0_st;
    reg signed [10:0] n22_fc1_u1_st;
    always @(posedge clk) if (n_vp[4]) n22_fc1_u1_st <= n19_fc1_d0_r;
    reg signed [10:0] n23_fc1_y1;
    always @(posedge clk) if (rst) n23_fc1_y1 <= 11'd0; else if (n_vp[6]) n23_fc1_y1 <= n22_fc1_u1_st;
    reg signed [10:0] n24_fc1_u2_st;
    always @(posedge clk) if (n_vp[5]) n24_fc1_u2_st <= n19_fc1_d0_r;
    reg signed [10:0] n25_fc1_y2;
    always @(posedge clk) if (rst) n25_fc1_y2 <= 11'd0; else if (n_vp[6]) n25_fc1_y2 <= n24_fc1_u2_st;
    reg signed [10:0] n26_fc1_y3;
    always @(posedge clk) if (rst) n26_fc1_y3 <= 11'd0; else if (n_vp[6]) n26_fc1_y3 <= n19_fc1_d0_r;
    wire signed [10:0] n27_fc1_sigmoid_l0_xm = ({11{n_vp[7]}} & n21_fc1_y0) | ({11{n_vp[8]}} & n23_fc1_y1) | ({11{n_vp[9]}} & n25_fc1_y2) | ({11{n_vp[10]}} & n26_fc1_y3);
    reg signed [10:0] n28_fc1_sigmoid_l0_xr;
    always @(posedge clk) if (rst) n28_fc1_sigmoid_l0_xr <= 11'd0; else if ((n_vp[7] | n_vp[8] | n_vp[9] | n_vp[10])) n28_fc1_sigmoid_l0_xr <= n27_fc1_sigmoid_l0_xm;
    wire signed [12:0] n29_fc1_sigmoid_ix_x = $signed({{2{n28_fc1_sigmoid_l0_xr[10]}}, n28_fc1_sigmoid_l0_xr});
    wire signed [12:0] n29_fc1_sigmoid_ix_i = (n29_fc1_sigmoid_ix_x < $signed(13'h1d52)) ? $signed(13'h0) : (n29_fc1_sigmoid_ix_x > $signed(13'h2ae)) ? $signed(13'h55c) : n29_fc1_sigmoid_ix_x - $signed(13'h1d52);
    wire [10:0] n29_fc1_sigmoid_ix = n29_fc1_sigmoid_ix_i[10:0];
    wire n29_fc1_sigmoid_ix_i_unused = &{1'b0, n29_fc1_sigmoid_ix_i[12:11]};
    reg [10:0] n30_fc1_sigmoid_l0_ar;
    always @(posedge clk) if (rst) n30_fc1_sigmoid_l0_ar <= 11'd0; else if ((n_vp[8] | n_vp[9] | n_vp[10] | n_vp[11])) n30_fc1_sigmoid_l0_ar <= $signed(n29_fc1_sigmoid_ix);
    wire [7:0] n31_fc1_sigmoid_l0_rom;
    tiny_sigmoid_exact_rom1 u_n31_fc1_sigmoid_l0_rom (.clk(clk), .en((n_vp[9] | n_vp[10] | n_vp[11] | n_vp[12])), .addr(n30_fc1_sigmoid_l0_ar), .q(n31_fc1_sigmoid_l0_rom));
    reg [7:0] n32_fc1_sigmoid_e0_st;
    always @(posedge clk) if (n_vp[10]) n32_fc1_sigmoid_e0_st <= $signed(n31_fc1_sigmoid_l0_rom);
    reg [7:0] n33_fc1_sigmoid_y0;
    always @(posedge clk) if (n_vp[13]) n33_fc1_sigmoid_y0 <= $signed(n32_fc1_sigmoid_e0_st);
    reg [7:0] n34_fc1_sigmoid_e1_st;
    always @(posedge clk) if (n_vp[11]) n34_fc1_sigmoid_e1_st <= $signed(n31_fc1_sigmoid_l0_rom);
    reg [7:0] n35_fc1_sigmoid_y1;
    always @(posedge clk) if (n_vp[13]) n35_fc1_sigmoid_y1 <= $signed(n34_fc1_sigmoid_e1_st);
    reg [7:0] n36_fc1_sigmoid_e2_st;
    always @(posedge clk) if (n_vp[12]) n36_fc1_sigmoid_e2_st <= $signed(n31_fc1_sigmoid_l0_rom);
    reg [7:0] n37_fc1_sigmoid_y2;
    always @(posedge clk) if (n_vp[13]) n37_fc1_sigmoid_y2 <= $signed(n36_fc1_sigmoid_e2_st);
    reg [7:0] n38_fc1_sigmoid_y3;
    always @(posedge clk) if (n_vp[13]) n38_fc1_sigmoid_y3 <= $signed(n31_fc1_sigmoid_l0_rom);

    assign out_data = {n38_fc1_sigmoid_y3, n37_fc1_sigmoid_y2, n35_fc1_sigmoid_y1, n33_fc1_sigmoid_y0};
endmodule
`default_nettype wire
